"""Training dataset: shards over (object, view), generated in parallel, resumable, atomic.

Each shard renders one stereo view of one object, samples grasp candidates on it, labels them
against the full mesh (antipodal.py), balances positives and negatives, and stores the images
as uint8 in one HDF5 file (chunked, lzf-compressed): ``images`` holds the 15-channel images
(the 12- and 3-channel ones are channel subsets of it, see images.channel_names) and
``kappler`` the 3-channel Kappler/Herzog images. Per example: label, object, category, view,
split. File attributes: object, category, view, seed, kind, counts, representation names.

A shard that exists is finished (it was renamed into place after a complete write) and is not
generated again; an object that cannot be used leaves a ``.skip.json`` with the reason. Views
are split into train and test by index (every fifth view is a test view), so no view is in both.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

import h5py
import numpy as np

from graspd.schema.errors import InvalidArgumentError
from graspd.schema.files import write_atomic
from services.common.objects import ObjectInfo, load_mesh
from services.common.progress import progress as progress_bar
from services.detection.candidates import sample_grasp_candidates
from services.detection.hand import HandGeometry
from services.detection.images import channel_names, grasp_images
from services.detection.params import CandidateParams, ImageParams
from services.detection.training.antipodal import (
    AntipodalParams,
    MeshSurface,
    ReferenceParams,
    label_candidates,
)
from services.detection.training.views import NoiseModel, stereo_view_cloud

log = logging.getLogger("graspd.dataset")
TEST_VIEW_EVERY = 5


@dataclass(frozen=True)
class ShardSpec:
    object: ObjectInfo
    view: int
    seed: int
    kind: str  # "real" (noisy views) or "cad" (ideal views)
    samples_per_view: int = 60
    # Keep at most this many examples per view (half positive), so that easy objects with
    # hundreds of positives per view do not dominate the dataset.
    max_examples: int = 100
    # The label (antipodal.py: "pairwise" or "reference"), its parameters, and on how many
    # independent samplings of the mesh surface it is evaluated: a candidate the samplings
    # dispute is dropped, not stored under a label a resampling would flip. These defaults
    # describe shards made before labels were named; shard_specs gives new ones theirs.
    label: str = "pairwise"
    label_params: AntipodalParams | ReferenceParams = field(default_factory=AntipodalParams)
    label_samplings: int = 1
    # Negatives kept per positive (1: balanced; the reference shipped a "5xNeg" model): more
    # of the negatives a view has, for training aimed at the top of the ranking.
    negatives_per_positive: int = 1

    @property
    def split(self) -> str:
        return "test" if self.view % TEST_VIEW_EVERY == TEST_VIEW_EVERY - 1 else "train"

    @property
    def filename(self) -> str:
        return f"{self.object.name}__v{self.view:04d}.h5"

    def rng_seed(self) -> list[int]:
        digest = hashlib.sha256(self.object.name.encode()).digest()
        return [self.seed, int.from_bytes(digest[:4], "little"), self.view]


def skip_reason(mesh, hand: HandGeometry, watertight: bool = False) -> str | None:
    """Why a mesh cannot be used, or None. ``watertight``: the generated objects must be (the
    YCB scans are kept as they are: 14 of the 51 have holes, which rendering and the labels'
    surface samples tolerate)."""
    if len(mesh.faces) < 4 or mesh.area <= 1e-8:
        return "degenerate mesh (no area)"
    if watertight and not mesh.is_watertight:
        return "not watertight"
    extents = np.sort(mesh.bounding_box_oriented.primitive.extents)
    if extents[0] < 1e-4:
        return "degenerate mesh (flat)"
    if extents[0] >= hand.max_width:
        return f"too large for the gripper: smallest side {extents[0] * 100:.1f} cm"
    return None


_MESHES: dict[tuple, tuple[object, list[MeshSurface], str | None]] = {}


def _mesh_for(spec: ShardSpec, hand: HandGeometry):
    """The object's mesh, its label_samplings surface samplings (seeds 0, 1, ...) and why it
    cannot be used, if it cannot."""
    key = (spec.object.name, spec.label_params, spec.label_samplings)
    if key not in _MESHES:
        try:
            mesh = load_mesh(spec.object)
            reason = skip_reason(mesh, hand, watertight=spec.object.source != "ycb")
        except Exception as exc:  # whatever makes a mesh unusable skips it, with the reason
            mesh, reason = None, f"unreadable mesh: {exc}"
        surfaces = (
            [
                MeshSurface.from_trimesh(mesh, spec.label_params, seed=s)
                for s in range(spec.label_samplings)
            ]
            if reason is None
            else []
        )
        _MESHES.clear()  # one object at a time per worker keeps memory flat
        _MESHES[key] = (mesh, surfaces, reason)
    return _MESHES[key]


def stable_labels(grasps, surfaces: list[MeshSurface], hand: HandGeometry, spec: ShardSpec):
    """(labels, undisputed): the label on the first sampling, and where every sampling
    agrees with it."""
    votes = np.stack(
        [label_candidates(grasps, s, hand, spec.label, spec.label_params) for s in surfaces]
    )
    return votes[0], (votes == votes[0]).all(axis=0)


def generate_shard(spec: ShardSpec, out_dir: str) -> dict:
    """Make one shard (or find it done). Returns its summary."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / spec.filename
    skip_path = out / f"{spec.object.name}.skip.json"
    if path.exists():
        with h5py.File(path, "r") as f:
            return {"shard": spec.filename, "status": "done", **json.loads(f.attrs["summary"])}
    if skip_path.exists():
        return {"shard": spec.filename, "status": "skipped", **json.loads(skip_path.read_text())}
    hand = HandGeometry()
    t0 = time.perf_counter()
    mesh, surfaces, reason = _mesh_for(spec, hand)
    if reason is not None:
        doc = {"object": spec.object.name, "reason": reason}
        write_atomic(skip_path, json.dumps(doc))
        log.warning("skipping %s: %s", spec.object.name, reason)
        return {"shard": spec.filename, "status": "skipped", **doc}
    rng = np.random.default_rng(spec.rng_seed())
    noise = NoiseModel() if spec.kind == "real" else None
    cloud = stereo_view_cloud(mesh, rng, noise)
    # Every candidate the palm model allows, as when the shipped datasets were generated: the
    # detector's reference filters (behind-hand check, aperture) keep a subset of these.
    params = CandidateParams(
        num_samples=spec.samples_per_view,
        seed=int(rng.integers(2**31)),
        workers=1,
        check_behind_hand=False,
        min_aperture=None,
        max_aperture=None,
    )
    cs = sample_grasp_candidates(cloud, hand, params)
    labels, undisputed = stable_labels(cs.grasps, surfaces, hand, spec)
    pos, neg = np.flatnonzero(labels & undisputed), np.flatnonzero(~labels & undisputed)
    ratio = spec.negatives_per_positive
    keep_n = min(len(pos), len(neg) // ratio, spec.max_examples // (1 + ratio))
    keep = np.sort(
        np.concatenate(
            [
                rng.choice(pos, keep_n, replace=False),
                rng.choice(neg, keep_n * ratio, replace=False),
            ]
        )
    )
    sub = cs.grasps[keep] if len(keep) else cs.grasps[:0]
    closing = cs.closing.take(keep, len(cs.grasps))
    images = grasp_images(
        sub, closing, cs.prepared.normals, cs.prepared.visibility, hand, ImageParams("15")
    )
    kappler = grasp_images(
        sub, closing, cs.prepared.normals, cs.prepared.visibility, hand, ImageParams("kappler")
    )
    summary = {
        "object": spec.object.name,
        "category": spec.object.category,
        "view": spec.view,
        "split": spec.split,
        "kind": spec.kind,
        "seed": spec.seed,
        "candidates": len(cs.grasps),
        "positives": len(pos),
        "disputed": int((~undisputed).sum()),
        "examples": len(keep),
        "seconds": round(time.perf_counter() - t0, 3),
    }
    _write_shard(path, images, kappler, labels[keep], sub, spec, summary)
    return {"shard": spec.filename, "status": "made", **summary}


def _write_shard(path: Path, images, kappler, labels, grasps, spec: ShardSpec, summary) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    n = len(labels)
    with h5py.File(tmp, "w") as f:
        chunk = (max(1, min(64, n)), *images.shape[1:])
        f.create_dataset("images", data=images, chunks=chunk if n else None, compression="lzf")
        f.create_dataset(
            "kappler",
            data=kappler,
            chunks=(chunk[0], *kappler.shape[1:]) if n else None,
            compression="lzf",
        )
        f.create_dataset("labels", data=labels.astype(np.uint8))
        f.create_dataset("positions", data=grasps.positions.astype(np.float32))
        f.create_dataset("rotations", data=grasps.rotations.astype(np.float32))
        f.create_dataset("widths", data=grasps.widths.astype(np.float32))
        f.attrs["summary"] = json.dumps(summary)
        f.attrs["images_channels"] = json.dumps(channel_names("15"))
        f.attrs["kappler_channels"] = json.dumps(channel_names("kappler"))
        f.attrs["spec"] = json.dumps({**asdict(spec), "object": asdict(spec.object)})
        f.attrs["label"] = spec.label
        f.attrs["label_params"] = json.dumps(asdict(spec.label_params))
    os.replace(tmp, path)


def shard_specs(
    objects: list[ObjectInfo],
    views: int,
    seed: int,
    kind: str,
    samples_per_view: int = 60,
    max_examples: int = 100,
    label: str = "reference",
    label_params: AntipodalParams | ReferenceParams | None = None,
    label_samplings: int = 3,
    negatives_per_positive: int = 1,
) -> list[ShardSpec]:
    """One spec per (object, view). The default label is the stable one: the reference's,
    voted on three samplings of the surface (docs/training.md, "The labels")."""
    if label_params is None:
        label_params = ReferenceParams() if label == "reference" else AntipodalParams()
    expected = ReferenceParams if label == "reference" else AntipodalParams
    if label not in ("reference", "pairwise"):
        raise InvalidArgumentError("label", f"must be reference or pairwise, got {label!r}")
    if not isinstance(label_params, expected):
        raise InvalidArgumentError("label_params", f"{label} takes {expected.__name__}")
    if label_samplings < 1:
        raise InvalidArgumentError("label_samplings", f"must be at least 1, got {label_samplings}")
    if not isinstance(negatives_per_positive, int) or negatives_per_positive < 1:
        raise InvalidArgumentError(
            "negatives_per_positive", f"must be an integer >= 1, got {negatives_per_positive!r}"
        )
    return [
        ShardSpec(
            o,
            v,
            seed,
            kind,
            samples_per_view,
            max_examples,
            label,
            label_params,
            label_samplings,
            negatives_per_positive,
        )
        for o in objects
        for v in range(views)
    ]


def check_resumable(specs: list[ShardSpec], out: Path) -> None:
    """Refuse to add shards to a folder whose shards were made with other settings (seed,
    kind, sampling, label): one dataset, one recipe. The object and view may differ."""
    if not specs:
        return
    want = asdict(specs[0])
    for path in sorted(out.glob("*.h5")):
        with h5py.File(path, "r") as f:
            have = json.loads(f.attrs["spec"])
        for key, value in want.items():
            if key in ("object", "view"):
                continue
            # Shards from before labels were named hold the pairwise label, sampled once.
            before = have.get(key, asdict(ShardSpec(specs[0].object, 0, 0, "real"))[key])
            if before != json.loads(json.dumps(value)):
                raise InvalidArgumentError(
                    key,
                    f"{out} holds shards made with {key}={before!r}, this run asks for "
                    f"{value!r}: generate into another --out",
                )
        return


def run_generation(
    specs: list[ShardSpec],
    out_dir: str | Path,
    workers: int = 0,
    scheduler: str | None = None,
    progress: bool = True,
) -> dict:
    """Generate every shard (process pool by default, Dask when a scheduler address is given)
    and write manifest.json. Returns the manifest."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    check_resumable(specs, out)
    results: list[dict] = []
    bar = progress_bar(len(specs), "shards", "shard", enabled=progress)
    for res in _map_shards(specs, str(out), workers, scheduler):
        results.append(res)
        bar.update(1)
        bar.set_postfix(examples=sum(r.get("examples", 0) for r in results))
    bar.close()
    manifest = summarize(results)
    if specs:
        first = specs[0]
        manifest["label"] = {
            "label": first.label,
            "params": asdict(first.label_params),
            "samplings": first.label_samplings,
        }
    write_atomic(out / "manifest.json", json.dumps(manifest, indent=1))
    return manifest


def _map_shards(specs, out: str, workers: int, scheduler: str | None) -> Iterator[dict]:
    if scheduler:
        from distributed import Client, as_completed

        with Client(scheduler) as client:
            futures = client.map(generate_shard, specs, out_dir=out, pure=False)
            for fut in as_completed(futures):
                yield fut.result()
        return
    from services.detection.parallel import map_unordered

    # Shards are submitted object by object, so a worker mostly finds its last mesh cached.
    yield from map_unordered(generate_shard, specs, workers, out)


def summarize(results: list[dict]) -> dict:
    made = [r for r in results if r["status"] in ("made", "done")]
    skipped = {r["object"]: r["reason"] for r in results if r["status"] == "skipped"}
    by_split: dict[str, int] = {}
    for r in made:
        by_split[r["split"]] = by_split.get(r["split"], 0) + r["examples"]
    return {
        "shards": len(made),
        "skipped_objects": skipped,
        "skipped_count": len(skipped),
        "examples": sum(r["examples"] for r in made),
        "examples_by_split": by_split,
        "candidates": sum(r["candidates"] for r in made),
        "positives_before_balancing": sum(r["positives"] for r in made),
        # candidates dropped because independent samplings of the surface disputed their label
        "disputed_dropped": sum(r.get("disputed", 0) for r in made),
    }


def dataset_objects(data_dir: str | Path) -> set[str]:
    """The names of the objects a dataset folder's shards hold (read from their summaries)."""
    names = set()
    for path in Path(data_dir).glob("*.h5"):
        with h5py.File(path, "r") as f:
            names.add(json.loads(f.attrs["summary"])["object"])
    return names


@dataclass
class LoadedData:
    images: np.ndarray  # (N, C, 60, 60) uint8
    labels: np.ndarray  # (N,) int64
    objects: np.ndarray  # (N,) object names
    categories: np.ndarray
    views: np.ndarray


def channel_selection(channels: str) -> tuple[str, list[int] | None]:
    """Which stored array and channels a representation reads."""
    if channels == "kappler":
        return "kappler", None
    names = channel_names("15")
    wanted = channel_names(channels)
    return "images", [names.index(n) for n in wanted]


def parse_view_range(text: str) -> range:
    """``"160-239"`` (both ends included) or ``"7"`` as a range of view indices."""
    first, sep, last = text.partition("-")
    try:
        lo = int(first)
        hi = int(last) if sep else lo
    except ValueError:
        raise ValueError(f"views: expected FIRST-LAST such as 160-239, got {text!r}") from None
    if lo < 0 or hi < lo:
        raise ValueError(f"views: need 0 <= FIRST <= LAST, got {text!r}")
    return range(lo, hi + 1)


def view_range_text(views: range) -> str:
    """The inverse of parse_view_range: ``range(160, 240)`` as ``"160-239"``."""
    return f"{views.start}-{views.stop - 1}"


def load_split(
    data_dir: str | Path,
    split: str | None,
    channels: str = "15",
    objects: set[str] | None = None,
    views: range | None = None,
) -> LoadedData:
    """All examples of one split ("train", "test" or None for both) in memory; ``views`` keeps
    only the shards of those view indices, so that a dataset larger than memory can be
    trained on in parts without folders of links.

    The images are read straight into one preallocated array: concatenating per-shard parts
    held every image twice, and the 80-view training split (254k 15-channel examples,
    13.7 GB) was killed for memory on a 24 GB machine."""
    key, sel = channel_selection(channels)
    shards: list[tuple[Path, dict, int]] = []
    for path in sorted(Path(data_dir).glob("*.h5")):
        with h5py.File(path, "r") as f:
            s = json.loads(f.attrs["summary"])
            if (
                (split and s["split"] != split)
                or (objects and s["object"] not in objects)
                or (views is not None and s["view"] not in views)
            ):
                continue
            n = len(f["labels"])
            if n:
                shards.append((path, s, n))
                shape = f[key].shape[1:]
    if not shards:
        where = f" in views {view_range_text(views)}" if views is not None else ""
        raise FileNotFoundError(f"no examples for split {split!r}{where} in {data_dir}")
    total = sum(n for _, _, n in shards)
    images = np.empty((total, *(shape if sel is None else (len(sel), *shape[1:]))), np.uint8)
    labels = np.empty(total, np.int64)
    names = np.empty(total, dtype=object)
    categories = np.empty(total, dtype=object)
    views = np.empty(total, np.int64)
    at = 0
    for path, s, n in shards:
        with h5py.File(path, "r") as f:
            if sel is None:
                f[key].read_direct(images, dest_sel=np.s_[at : at + n])
            else:
                images[at : at + n] = f[key][...][:, sel]
            labels[at : at + n] = f["labels"][...]
        names[at : at + n] = s["object"]
        categories[at : at + n] = s["category"]
        views[at : at + n] = s["view"]
        at += n
    return LoadedData(images, labels, names, categories, views)
