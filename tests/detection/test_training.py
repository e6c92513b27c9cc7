"""A tiny end-to-end pass of the training pipeline: generate, resume, train, resume, evaluate."""

import hashlib
import json
from dataclasses import asdict

import h5py
import numpy as np
import pytest
import trimesh

from graspd.schema.errors import InvalidArgumentError
from services.common.objects import (
    CATEGORIES,
    TEST_OBJECTS,
    ObjectInfo,
    resolve_object_set,
    train_objects,
)
from services.detection.hand import HandGeometry
from services.detection.training.dataset import (
    load_split,
    parse_view_range,
    run_generation,
    shard_specs,
    skip_reason,
)
from services.detection.training.train import SolverParams, train

TINY = dict(samples_per_view=25, max_examples=40)


def test_the_27_test_objects_are_graspable_light_and_never_trained_on():
    assert len(TEST_OBJECTS) == 27
    assert {o.category for o in TEST_OBJECTS.values()} == set(CATEGORIES)
    assert all(o.mass_kg is not None and o.mass_kg <= 0.5 for o in TEST_OBJECTS.values())
    assert not {o.name for o in train_objects()} & set(TEST_OBJECTS)
    from services.common.objects import load_mesh
    from services.robot.baxter import PAD_GAP_CLOSED, PAD_GAP_OPEN

    for obj in TEST_OBJECTS.values():
        ext = np.sort(load_mesh(obj).bounding_box_oriented.primitive.extents)
        fits = (ext >= PAD_GAP_CLOSED + 0.002) & (ext <= PAD_GAP_OPEN - 0.002)
        assert fits.any(), f"{obj.name}: sides {np.round(ext * 1000, 1)} mm"


def test_unknown_object_names_are_rejected():
    from graspd.schema.errors import InvalidArgumentError

    with pytest.raises(InvalidArgumentError, match="objects: unknown object"):
        resolve_object_set("005_tomato_soup_can,not_an_object")


def test_degenerate_and_oversized_meshes_have_reasons():
    hand = HandGeometry()
    flat = trimesh.Trimesh([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0]], [[0, 1, 2]])
    assert "degenerate" in skip_reason(flat, hand)
    big = trimesh.creation.box(extents=[0.2, 0.2, 0.2])
    assert "too large" in skip_reason(big, hand)
    assert skip_reason(trimesh.creation.box(extents=[0.05, 0.06, 0.1]), hand) is None


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("ds")
    objs = resolve_object_set("065-e_cups,proc_box_000,002_master_chef_can")
    objs.append(ObjectInfo("urdf_9999", "other", source="random_urdfs"))  # no such file
    # Today's pairwise label, sampled once: the relabel and sensitivity tests below relabel it.
    specs = shard_specs(objs, 5, 7, "real", **TINY, label="pairwise", label_samplings=1)
    manifest = run_generation(specs, out, workers=2, progress=False)
    return out, specs, manifest


def test_generation_counts_skips_and_splits_by_view(tiny_dataset):
    out, _, manifest = tiny_dataset
    assert manifest["shards"] == 10
    assert set(manifest["skipped_objects"]) == {"002_master_chef_can", "urdf_9999"}
    assert "too large" in manifest["skipped_objects"]["002_master_chef_can"]
    assert "unreadable" in manifest["skipped_objects"]["urdf_9999"]
    assert manifest["examples_by_split"]["test"] > 0 and manifest["examples_by_split"]["train"]
    train_views = set(load_split(out, "train").views)
    test_views = set(load_split(out, "test").views)
    assert not train_views & test_views
    data = load_split(out, None)
    assert data.images.dtype == np.uint8 and data.images.shape[1:] == (15, 60, 60)
    assert data.labels.mean() == pytest.approx(0.5)  # balanced per view
    assert load_split(out, None, "kappler").images.shape[1] == 3
    assert load_split(out, None, "3").images.shape[1] == 3
    # Read into one array in shard order: the same examples as each shard holds.
    three, at = load_split(out, None, "3"), 0
    for path in sorted(out.glob("*.h5")):
        with h5py.File(path, "r") as f:
            n, name = len(f["labels"]), json.loads(f.attrs["summary"])["object"]
            assert (data.images[at : at + n] == f["images"][...]).all()
            assert (three.images[at : at + n] == f["images"][...][:, 12:]).all()
            assert (data.labels[at : at + n] == f["labels"][...]).all()
            assert set(data.objects[at : at + n]) <= {name}
            at += n
    assert at == len(data.labels)
    assert json.loads((out / "manifest.json").read_text()) == manifest


def test_a_view_range_keeps_only_those_shards_and_a_bad_one_is_refused(
    tiny_dataset, tmp_path, capsys
):
    from graspd.cli import main

    out, _, _ = tiny_dataset
    everything = load_split(out, "train")
    part = load_split(out, "train", views=range(1, 3))
    assert set(part.views) == {1, 2}
    assert len(part.labels) == int(np.isin(everything.views, [1, 2]).sum())
    with pytest.raises(FileNotFoundError, match="views 0-2"):
        load_split(out, "test", views=range(0, 3))  # view 4 is the only test view
    assert parse_view_range("160-239") == range(160, 240) and parse_view_range("7") == range(7, 8)
    for bad in ("9-3", "a-b", "-4"):
        with pytest.raises(ValueError, match="views"):
            parse_view_range(bad)
    args = ["train", "--data", str(out), "--out", str(tmp_path / "w.pt"), "--views", "9-3"]
    with pytest.raises(SystemExit):
        main(args)
    assert "views: need 0 <= FIRST <= LAST" in capsys.readouterr().err
    assert not (tmp_path / "w.pt").exists()


def test_generation_resumes_without_redoing_finished_shards(tiny_dataset):
    out, specs, _ = tiny_dataset
    shards = sorted(out.glob("*.h5"))
    mtimes = {p: p.stat().st_mtime_ns for p in shards}
    shards[0].unlink()
    from services.detection.training.dataset import _map_shards

    statuses = {r["shard"]: r["status"] for r in _map_shards(specs, str(out), 1, None)}
    assert statuses[shards[0].name] == "made"
    assert sum(s == "done" for s in statuses.values()) == len(shards) - 1
    for p in shards[1:]:
        assert p.stat().st_mtime_ns == mtimes[p]


def test_generation_on_a_dask_cluster_bound_to_loopback(tmp_path):
    distributed = pytest.importorskip("distributed")
    specs = shard_specs(resolve_object_set("proc_cylinder_001"), 1, 3, "cad", **TINY)
    with distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=False,
        protocol="tcp",
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        manifest = run_generation(
            specs, tmp_path, scheduler=cluster.scheduler_address, progress=False
        )
    assert manifest["shards"] == 1 and manifest["examples"] > 0


def test_training_resumes_and_evaluation_reports_metrics(tiny_dataset, tmp_path, capsys):
    out, _, _ = tiny_dataset
    data, test = load_split(out, "train"), load_split(out, "test")
    weights = tmp_path / "tiny.pt"
    solver = SolverParams(iterations=6, batch_size=16, checkpoint_every=3, eval_every=3)
    first = train(data, weights, "15", solver, test, progress=False)
    assert first["iterations"] == 6 and len(first["curve"]) == 2
    more = SolverParams(iterations=9, batch_size=16, checkpoint_every=3, eval_every=3)
    resumed = train(data, weights, "15", more, test, progress=False)
    assert [p["iteration"] for p in resumed["curve"]] == [3, 6, 9]  # continued, not restarted
    # The run's manifest beside the weights: its settings, machine and the weights' sha256.
    sidecar = json.loads(weights.with_name(weights.name + ".json").read_text())
    assert sidecar["weights_sha256"] == hashlib.sha256(weights.read_bytes()).hexdigest()
    assert sidecar["solver"]["iterations"] == 9 and sidecar["machine"]["cpu"]["model"]
    # A checkpoint resumes only under its own settings: another learning rate is refused.
    other = SolverParams(iterations=12, batch_size=16, base_lr=0.01, checkpoint_every=3)
    with pytest.raises(InvalidArgumentError) as info:
        train(data, weights, "15", other, test, progress=False)
    assert info.value.field == "base_lr"
    from graspd.cli import main

    assert main(["evaluate", "--weights", str(weights), "--data", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["examples"] == len(test.labels)
    assert 0.0 <= doc["accuracy"] <= 1.0 and 0.0 <= doc["rahp_99"] <= 1.0
    # RAHP at 95% and average precision beside them, each with its interval over views, and
    # the intervals over objects
    assert doc["rahp_99"] <= doc["rahp_95"] <= 1.0 and 0.0 <= doc["ap"] <= 1.0
    for name in ("accuracy", "rahp_99", "rahp_95", "ap"):
        assert len(doc[f"{name}_ci95"]) == 2
    assert doc["resampled_objects"] >= 1 and set(doc["objects_ci95"]) >= {"accuracy", "ap"}
    assert doc["pr_points"] and {"precision", "recall", "threshold"} <= set(doc["pr_points"][0])
    args = ["evaluate", "--weights", str(weights), "--data", str(out), "--mirror-average"]
    assert main([*args, "--json"]) == 0
    mirrored = json.loads(capsys.readouterr().out)
    assert mirrored["mirror_average"] and mirrored["examples"] == doc["examples"]
    # intervals over the views, and a net against itself differs by nothing
    lo, hi = doc["accuracy_ci95"]
    assert lo <= doc["accuracy"] <= hi
    assert doc["resampled_views"] == len(set(zip(test.objects, test.views, strict=True)))
    assert main([*args[:-1], "--baseline", str(weights), "--bootstrap", "50", "--json"]) == 0
    paired = json.loads(capsys.readouterr().out)["baseline"]
    assert paired["accuracy"] == doc["accuracy"] and paired["rahp_99"] == doc["rahp_99"]
    assert paired["accuracy_difference_ci95"] == [0.0, 0.0]
    assert paired["rahp_99_difference_ci95"] == [0.0, 0.0]
    # mirror averaging paired against one pass of the same net: the baseline is the one pass
    one_pass = [*args, "--baseline", str(weights), "--baseline-one-pass", "--bootstrap", "50"]
    assert main([*one_pass, "--json"]) == 0
    averaged = json.loads(capsys.readouterr().out)
    assert averaged["accuracy"] == mirrored["accuracy"] and averaged["mirror_average"]
    base = averaged["baseline"]
    assert base["accuracy"] == doc["accuracy"] and not base["mirror_average"]
    lo, hi = base["accuracy_difference_ci95"]
    assert lo <= averaged["accuracy"] - doc["accuracy"] <= hi
    from benchmarks.phase_plots import curve_points
    from benchmarks.phase_plots import main as plot_main

    (tmp_path / "eval.json").write_text(json.dumps(doc))
    png = tmp_path / "phases.png"
    assert (
        plot_main(
            [
                "--phases",
                str(weights),
                str(weights),
                "--evals",
                f"views={tmp_path / 'eval.json'}",
                "--out",
                str(png),
            ]
        )
        == 0
    )
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"
    # the second phase's evaluations count on from the first one's iterations
    assert [p["total_iteration"] for p in curve_points([weights, weights])] == [3, 6, 9, 12, 15, 18]
    capsys.readouterr()
    assert main([*args[:-1], "--views", "3-4", "--bootstrap", "0", "--json"]) == 0
    ranged = json.loads(capsys.readouterr().out)
    assert ranged["views"] == "3-4" and ranged["examples"] == doc["examples"]  # 4: the test view
    assert main([*args[:-1], "--bootstrap", "-1"]) == 2
    assert "bootstrap: must be an integer >= 0" in capsys.readouterr().err


def test_training_precision_is_recorded_and_a_bad_one_is_refused(tiny_dataset, tmp_path):
    from graspd.schema.errors import InvalidArgumentError
    from services.detection.classifier import GraspClassifier, bf16_native

    out, _, _ = tiny_dataset
    data = load_split(out, "train")
    solver = SolverParams(iterations=2, batch_size=16, eval_every=2, precision="float32")
    meta = train(data, tmp_path / "f32.pt", "15", solver, None, progress=False)
    assert meta["precision"] == "float32"
    auto = train(
        data,
        tmp_path / "auto.pt",
        "15",
        SolverParams(iterations=2, batch_size=16),
        None,
        progress=False,
    )
    assert auto["precision"] == ("bfloat16" if bf16_native() else "float32")
    # the weights file loads like any other, whatever the run trained in
    net = GraspClassifier.load(tmp_path / "auto.pt", precision="float32")
    assert net.score(data.images[:4]).shape == (4,)
    with pytest.raises(InvalidArgumentError, match="precision"):
        train(data, tmp_path / "bad.pt", "15", SolverParams(precision="fp16"), None)


def test_relabel_reproduces_the_stored_labels_and_widens_monotonically(tiny_dataset, tmp_path):
    from graspd.schema.errors import InvalidArgumentError
    from services.detection.training.antipodal import AntipodalParams
    from services.detection.training.relabel import run_relabel

    out, _, _ = tiny_dataset
    before = {p: p.stat().st_mtime_ns for p in out.glob("*.h5")}
    for p in before:
        with h5py.File(p, "r") as f:
            assert json.loads(f.attrs["label_params"])["perturbation_m"] == 0.001
    same = run_relabel(out, tmp_path / "same", AntipodalParams(), workers=1, progress=False)
    assert same["relabel"]["changed"] == 0 and same["shards"] == 10
    assert set(same["skipped_objects"]) == {"002_master_chef_can", "urdf_9999"}
    wide = run_relabel(
        out, tmp_path / "wide", AntipodalParams(contact_band_m=0.004), workers=1, progress=False
    )
    stored, relabelled = load_split(out, None), load_split(tmp_path / "wide", None)
    assert (relabelled.images == stored.images).all()  # images are copied, not remade
    # a wider contact band only adds contacts: every stored positive stays positive
    assert (relabelled.labels >= stored.labels).all()
    assert wide["relabel"]["positives"] == int(relabelled.labels.sum())
    assert wide["relabel"]["changed"] == int((relabelled.labels != stored.labels).sum())
    # resumable, and the source is never written
    made = {p: p.stat().st_mtime_ns for p in (tmp_path / "wide").glob("*.h5")}
    again = run_relabel(
        out, tmp_path / "wide", AntipodalParams(contact_band_m=0.004), workers=1, progress=False
    )
    assert again["relabel"] == wide["relabel"]
    assert {p: p.stat().st_mtime_ns for p in (tmp_path / "wide").glob("*.h5")} == made
    assert {p: p.stat().st_mtime_ns for p in out.glob("*.h5")} == before
    with pytest.raises(InvalidArgumentError, match="out: must differ"):
        run_relabel(out, out, AntipodalParams(), progress=False)
    with pytest.raises(InvalidArgumentError, match="contact_band_m"):
        AntipodalParams(contact_band_m=-0.001)


def test_label_sensitivity_reproduces_the_stored_labels(tiny_dataset, tmp_path, capsys):
    from benchmarks.label_sensitivity import VARIANTS, main

    out, _, _ = tiny_dataset
    assert main(["--data", str(out), "--split", "all", "--json", str(tmp_path / "s.json")]) == 0
    doc = json.loads((tmp_path / "s.json").read_text())
    assert doc["examples"] == len(load_split(out, None).labels)
    assert set(doc["variants"]) == set(VARIANTS)
    assert doc["variants"]["default (stored)"]["agreement"] == 1.0
    # a wider band and a looser cone only add positives; a tighter cone only removes them
    pos = {k: v["positive_share"] for k, v in doc["variants"].items()}
    assert pos["contact band 4 mm"] >= pos["contact band 3 mm"] >= pos["default (stored)"]
    assert pos["normals within 10 deg"] <= pos["default (stored)"] <= pos["normals within 20 deg"]
    assert 0.0 <= doc["resampling_agreement"]["0.75 mm"] <= 1.0
    assert "does not reproduce" not in capsys.readouterr().err


def test_int8_calibration_and_a_backend_paired_against_float32_torch(tiny_dataset, tmp_path):
    import json

    from graspd.cli import main
    from services.detection import backends
    from services.detection.classifier import DEFAULT_WEIGHTS, sha256
    from services.detection.training.evaluate import evaluate

    out, _, _ = tiny_dataset
    cal = tmp_path / "cal.json"
    assert main(["calibrate", "--data", str(out), "--examples", "64", "--out", str(cal)]) == 0
    doc = json.loads(cal.read_text())
    assert doc["weights_sha256"] == sha256(DEFAULT_WEIGHTS["15"]) and doc["examples"] == 64
    low, high = doc["conv2_input"]
    assert low < 0 < high  # the first pooling's output is signed: no ReLU before it
    if not backends.openvino_available():
        return
    r = evaluate(
        None,
        out,
        "test",
        "15",
        precision="float32",
        backend="openvino",
        baseline_backend="torch",
        baseline_precision="float32",
        bootstrap=50,
    )
    assert (r["backend"], r["precision"]) == ("openvino", "float32")
    b = r["baseline"]
    assert (b["backend"], b["precision"]) == ("torch", "float32")
    assert b["accuracy"] == pytest.approx(r["accuracy"]) and "accuracy_difference_ci95" in b
    assert r["weights_sha256"] == doc["weights_sha256"] and r["machine"]["cpu"]["model"]


def test_generation_with_the_reference_label_drops_disputed_candidates(tmp_path):
    from services.detection.training.antipodal import ReferenceParams
    from services.detection.training.relabel import run_relabel

    objs = resolve_object_set("proc_box_000,065-e_cups")
    specs = shard_specs(objs, 2, 7, "real", **TINY, label="reference", label_samplings=2)
    manifest = run_generation(specs, tmp_path / "ref", workers=1, progress=False)
    assert manifest["shards"] == 4 and manifest["examples"] > 0
    assert manifest["label"]["label"] == "reference" and manifest["label"]["samplings"] == 2
    assert manifest["label"]["params"] == asdict(ReferenceParams())
    for path in (tmp_path / "ref").glob("*.h5"):
        with h5py.File(path, "r") as f:
            assert f.attrs["label"] == "reference"
            s = json.loads(f.attrs["summary"])
            assert s["examples"] <= s["candidates"] - s["disputed"]
    assert manifest["disputed_dropped"] == sum(
        json.loads(h5py.File(p, "r").attrs["summary"])["disputed"]
        for p in (tmp_path / "ref").glob("*.h5")
    )
    # One folder, one recipe: the other label (or another sampling) is refused there.
    other = shard_specs(objs, 3, 7, "real", **TINY, label="pairwise")
    with pytest.raises(InvalidArgumentError) as info:
        run_generation(other, tmp_path / "ref", workers=1, progress=False)
    assert info.value.field == "label"
    more = shard_specs(objs, 3, 7, "real", **TINY, label="reference", label_samplings=3)
    with pytest.raises(InvalidArgumentError, match="label_samplings"):
        run_generation(more, tmp_path / "ref", workers=1, progress=False)
    with pytest.raises(InvalidArgumentError, match="label"):
        shard_specs(objs, 1, 7, "real", label="other")
    # Relabelling under the same label reproduces the stored labels (the first sampling).
    same = run_relabel(
        tmp_path / "ref", tmp_path / "same", ReferenceParams(), 1, False, label="reference"
    )
    assert same["relabel"]["label"] == "reference" and same["relabel"]["changed"] == 0


def test_precision_aimed_options_negatives_hard_negatives_and_ensembles(tiny_dataset, tmp_path):
    from services.detection.training.evaluate import evaluate
    from services.detection.training.train import hard_negative_pool

    # More negatives than positives, where the views have them.
    objs = resolve_object_set("proc_box_000")
    specs = shard_specs(
        objs, 2, 7, "real", **TINY, label="pairwise", label_samplings=1, negatives_per_positive=3
    )
    manifest = run_generation(specs, tmp_path / "neg3", workers=1, progress=False)
    data = load_split(tmp_path / "neg3", None)
    assert manifest["examples"] > 0 and data.labels.mean() == pytest.approx(0.25)
    with pytest.raises(InvalidArgumentError, match="negatives_per_positive"):
        shard_specs(objs, 1, 7, "real", negatives_per_positive=0)
    # Hard negatives: the highest-scored negatives repeated; none without copies.
    labels = np.array([1, 0, 0, 0, 1, 0])
    scores = np.array([0.9, 0.8, 0.1, 0.7, 0.6, 0.2])
    solver = SolverParams(hard_negative_copies=2, hard_negative_share=0.5)
    pool = hard_negative_pool(labels, scores, solver)
    assert sorted(pool.tolist()) == [0, 1, 1, 1, 2, 3, 3, 3, 4, 5]
    assert hard_negative_pool(labels, None, SolverParams()) == 6
    with pytest.raises(InvalidArgumentError, match="hard_negatives_from"):
        hard_negative_pool(labels, None, solver)
    # An ensemble of one net with itself scores as the net alone.
    out, _, _ = tiny_dataset
    train_data, test = load_split(out, "train"), load_split(out, "test")
    weights = tmp_path / "w.pt"
    train(
        train_data, weights, "15", SolverParams(iterations=3, batch_size=16), None, progress=False
    )
    hard = SolverParams(iterations=3, batch_size=16, hard_negative_copies=2)
    scores = np.linspace(0, 1, len(train_data.labels))
    meta = train(train_data, tmp_path / "h.pt", "15", hard, None, False, hard_scores=scores)
    assert meta["iterations"] == 3 and meta["solver"]["hard_negative_copies"] == 2
    from graspd.cli import main

    assert main(["evaluate", "--weights", str(weights), "--data", str(out), "--split", "all",
                 "--exclude-objects", "065-e_cups", "--bootstrap", "0", "--json",
                 str(tmp_path / "e.json")]) == 0  # fmt: skip
    assert json.loads((tmp_path / "e.json").read_text())["objects"] == 1  # proc_box_000 alone
    one = evaluate(weights, out, "test", bootstrap=0)
    two = evaluate(weights, out, "test", bootstrap=0, ensemble=[weights])
    assert two["ensemble"] == [str(weights)] and one["ensemble"] is None
    assert two["accuracy"] == one["accuracy"] and two["examples"] == len(test.labels)
