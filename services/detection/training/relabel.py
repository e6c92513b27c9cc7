"""Relabel a dataset's stored candidates under other antipodal-label parameters.

The label depends on the candidate's pose and the full mesh only, and every shard stores the
poses of its examples, so a dataset can be labelled again without rendering a view or making
an image: each shard of the source folder is copied to the destination with its labels
recomputed (antipodal.py, the mesh surface sampled as generation samples it). Examples are not
rebalanced: the new positive share is in each shard's summary and the manifest. Resumable and
atomic as generation is (a destination shard that exists is finished); the source is never
written.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from dataclasses import asdict
from pathlib import Path

import h5py
import numpy as np

from graspd.schema.errors import InvalidArgumentError
from graspd.schema.files import write_atomic
from services.common.objects import ObjectInfo, load_mesh
from services.common.progress import progress as progress_bar
from services.detection.grasps import Grasps
from services.detection.hand import HandGeometry
from services.detection.training.antipodal import (
    AntipodalParams,
    MeshSurface,
    ReferenceParams,
    label_candidates,
)
from services.detection.training.dataset import summarize

_SURFACE: dict[str, MeshSurface] = {}


def _surface(obj: ObjectInfo, params: AntipodalParams | ReferenceParams) -> MeshSurface:
    if obj.name not in _SURFACE:
        _SURFACE.clear()  # shards come object by object: one mesh per worker at a time
        _SURFACE[obj.name] = MeshSurface.from_trimesh(load_mesh(obj), params)
    return _SURFACE[obj.name]


def relabel_shard(
    src: str, out_dir: str, params: AntipodalParams | ReferenceParams, label: str = "pairwise"
) -> dict:
    """Copy one shard with its labels recomputed (or find it done). Returns its summary."""
    dst = Path(out_dir) / Path(src).name
    if dst.exists():
        with h5py.File(dst, "r") as f:
            return {"shard": dst.name, "status": "done", **json.loads(f.attrs["summary"])}
    with h5py.File(src, "r") as f:
        summary = json.loads(f.attrs["summary"])
        spec = json.loads(f.attrs["spec"])
        obj = ObjectInfo(**spec["object"])
        old = f["labels"][...].astype(bool)
        grasps = Grasps(
            f["positions"][...].astype(np.float64),
            f["rotations"][...].astype(np.float64),
            f["widths"][...].astype(np.float64),
        )
        new = (
            label_candidates(grasps, _surface(obj, params), HandGeometry(), label, params)
            if len(old)
            else old
        )
        summary["relabel"] = {
            "label": label,
            "params": asdict(params),
            "positives": int(new.sum()),
            "stored_positives": int(old.sum()),
            "changed": int((new != old).sum()),
        }
        tmp = dst.with_name(f".{dst.name}.{os.getpid()}.tmp")
        with h5py.File(tmp, "w") as g:
            for key in f:
                if key != "labels":
                    f.copy(f[key], g, key)
            g.create_dataset("labels", data=new.astype(np.uint8))
            for key, value in f.attrs.items():
                g.attrs[key] = value
            g.attrs["summary"] = json.dumps(summary)
            g.attrs["label"] = label
            g.attrs["label_params"] = json.dumps(asdict(params))
    os.replace(tmp, dst)
    return {"shard": dst.name, "status": "made", **summary}


def _map(shards: list[str], out: str, params, workers: int, label: str) -> Iterator[dict]:
    from services.detection.parallel import map_unordered

    yield from map_unordered(relabel_shard, shards, workers, out, params, label)


def run_relabel(
    data_dir: str | Path,
    out_dir: str | Path,
    params: AntipodalParams | ReferenceParams,
    workers: int = 0,
    progress: bool = True,
    label: str = "pairwise",
) -> dict:
    """Relabel every shard of ``data_dir`` into ``out_dir`` and write its manifest.json."""
    src, out = Path(data_dir), Path(out_dir)
    if not src.is_dir():
        raise InvalidArgumentError("data", f"{src} is not a dataset folder")
    if out.resolve() == src.resolve():
        raise InvalidArgumentError("out", "must differ from --data: the source is kept as it is")
    shards = [str(p) for p in sorted(src.glob("*.h5"))]
    if not shards:
        raise InvalidArgumentError("data", f"no shards (*.h5) in {src}")
    out.mkdir(parents=True, exist_ok=True)
    for skip in src.glob("*.skip.json"):
        if not (out / skip.name).exists():
            write_atomic(out / skip.name, skip.read_text())
    results = []
    bar = progress_bar(len(shards), "relabel", "shard", enabled=progress)
    for res in _map(shards, str(out), params, workers, label):
        results.append(res)
        bar.update(1)
    bar.close()
    for skip in out.glob("*.skip.json"):
        results.append({"status": "skipped", **json.loads(skip.read_text())})
    manifest = summarize(results)
    made = [r for r in results if "relabel" in r]
    manifest["relabel"] = {
        "source": str(src),
        "label": label,
        "params": asdict(params),
        "positives": sum(r["relabel"]["positives"] for r in made),
        "stored_positives": sum(r["relabel"]["stored_positives"] for r in made),
        "changed": sum(r["relabel"]["changed"] for r in made),
    }
    write_atomic(out / "manifest.json", json.dumps(manifest, indent=1))
    return manifest
