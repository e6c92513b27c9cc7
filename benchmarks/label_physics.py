"""Labels checked against physics: close a simulated gripper at each candidate's pose on the
object's mesh alone, lift, and see whether it holds, then compare with each label.

The gripper floats (no arm): GPD's hand (1 cm fingers, 6 cm deep, 2 cm high, opening 10 cm:
the hand the candidates were made for) with the robot service's contact settings: pad friction
(1.0 x the object's 0.7), the pads' torsional friction, a 10 N squeeze, pybullet 1/240 s steps
with 150 solver iterations (services/robot/settings.py). The object is its V-HACD collision
parts with its mass. Per candidate: place the open hand (a hand already inside the object is a
collision: not held), hold the object still and close for 0.6 s, release it and lift the hand
10 cm in 1 s, hold 0.5 s: held when the object rose with the hand between both fingers.

Candidates come from noisy two-sensor views as the dataset generator makes them; per view up
to --per-class candidates of each of the four classes (positive/negative under each label), so
that every label's positives and negatives are well represented.

    python -m benchmarks.label_physics --objects train --views 2 --per-class 6 --json out.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pybullet as pb

from benchmarks.label_agreement import candidates_of
from graspd.schema.files import write_atomic
from graspd.schema.machine import benchmark_fields
from graspd.schema.transforms import quaternions_from_rotations
from services.common.objects import load_mesh, resolve_object_set
from services.detection.hand import HandGeometry
from services.detection.training.antipodal import (
    AntipodalParams,
    MeshSurface,
    ReferenceParams,
    label_candidates,
)
from services.detection.training.dataset import skip_reason
from services.robot.object_models import read_hulls_obj, vhacd_parts, write_hulls_obj
from services.robot.settings import ControlSettings, PhysicsSettings
from services.robot.world import configure_physics

LABELS = {"pairwise": AntipodalParams(), "reference": ReferenceParams()}
CLOSE_S, LIFT_S, HOLD_S, LIFT_M = 0.6, 1.0, 0.5, 0.10


def cached_parts(mesh, cache: Path, name: str) -> list[np.ndarray]:
    """The object's V-HACD parts (as the robot decomposes its objects), kept in ``cache``."""
    path = cache / f"{name}.obj"
    if not path.is_file():
        write_atomic(path, write_hulls_obj(vhacd_parts(mesh), name))
    return read_hulls_obj(path.read_text())


class FloatingHand:
    """GPD's hand as a pybullet body: a palm and two prismatic fingers along its y axis."""

    def __init__(self, client: int, hand: HandGeometry, physics: PhysicsSettings) -> None:
        self.c, self.hand = client, hand
        fw, d, h, ihw = hand.finger_width, hand.depth, hand.height, hand.inner_half_width
        palm = pb.createCollisionShape(
            pb.GEOM_BOX, halfExtents=[0.005, ihw + fw, h / 2], physicsClientId=client
        )
        finger = pb.createCollisionShape(
            pb.GEOM_BOX, halfExtents=[d / 2, fw / 2, h / 2], physicsClientId=client
        )
        self.body = pb.createMultiBody(
            baseMass=1.0,
            baseCollisionShapeIndex=palm,
            basePosition=[0, 0, 5],
            linkMasses=[0.05, 0.05],
            linkCollisionShapeIndices=[finger, finger],
            linkVisualShapeIndices=[-1, -1],
            linkPositions=[[0.005 + d / 2, -(ihw + fw / 2), 0], [0.005 + d / 2, ihw + fw / 2, 0]],
            linkOrientations=[[0, 0, 0, 1]] * 2,
            linkInertialFramePositions=[[0, 0, 0]] * 2,
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * 2,
            linkParentIndices=[0, 0],
            linkJointTypes=[pb.JOINT_PRISMATIC] * 2,
            linkJointAxis=[[0, 1, 0], [0, -1, 0]],
            physicsClientId=client,
        )
        for link in (0, 1):
            pb.changeDynamics(
                self.body,
                link,
                lateralFriction=physics.finger_lateral_friction,
                spinningFriction=physics.pad_spinning_friction,
                jointLowerLimit=0.0,
                jointUpperLimit=ihw,
                physicsClientId=client,
            )
        self.hold = pb.createConstraint(
            self.body, -1, -1, -1, pb.JOINT_FIXED, [0, 0, 0], [0, 0, 0], [0, 0, 5],
            physicsClientId=client,
        )  # fmt: skip

    def place(self, position: np.ndarray, quaternion: np.ndarray) -> None:
        # The palm's centre sits 5 mm behind the hand's base, the candidate's position.
        rot = np.array(pb.getMatrixFromQuaternion(quaternion)).reshape(3, 3)
        base = position - 0.005 * rot[:, 0]
        pb.resetBasePositionAndOrientation(self.body, base, quaternion, physicsClientId=self.c)
        pb.changeConstraint(self.hold, base, quaternion, maxForce=2000, physicsClientId=self.c)
        for j in (0, 1):
            pb.resetJointState(self.body, j, 0.0, 0.0, physicsClientId=self.c)
        self.base, self.quat = base, quaternion

    def squeeze(self, force: float) -> None:
        pb.setJointMotorControlArray(
            self.body, [0, 1], pb.VELOCITY_CONTROL, targetVelocities=[0.1, 0.1],
            forces=[force, force], physicsClientId=self.c,
        )  # fmt: skip

    def move_to(self, base: np.ndarray) -> None:
        pb.changeConstraint(self.hold, base, self.quat, maxForce=2000, physicsClientId=self.c)


def trial(client, hand: FloatingHand, obj: int, grasp_pos, grasp_quat, physics, force) -> str:
    """held | dropped | no_contact | collision"""
    pb.resetBasePositionAndOrientation(obj, [0, 0, 0], [0, 0, 0, 1], physicsClientId=client)
    pb.resetBaseVelocity(obj, [0, 0, 0], [0, 0, 0], physicsClientId=client)
    hand.place(grasp_pos, grasp_quat)
    pb.setJointMotorControlArray(
        hand.body, [0, 1], pb.VELOCITY_CONTROL, targetVelocities=[0, 0], forces=[0, 0],
        physicsClientId=client,
    )  # fmt: skip
    pb.performCollisionDetection(physicsClientId=client)
    if any(c[8] < -0.002 for c in pb.getContactPoints(hand.body, obj, physicsClientId=client)):
        return "collision"
    fix = pb.createConstraint(
        obj, -1, -1, -1, pb.JOINT_FIXED, [0, 0, 0], [0, 0, 0], [0, 0, 0], physicsClientId=client
    )
    hand.squeeze(force)
    steps = round(1.0 / physics.time_step_s)
    for _ in range(int(CLOSE_S * steps)):
        pb.stepSimulation(physicsClientId=client)
    pb.removeConstraint(fix, physicsClientId=client)

    def touching() -> set[int]:
        return {c[3] for c in pb.getContactPoints(hand.body, obj, physicsClientId=client)}

    if not {0, 1} <= touching():
        return "no_contact"
    start = np.array(pb.getBasePositionAndOrientation(obj, physicsClientId=client)[0])
    n_lift = int(LIFT_S * steps)
    for i in range(1, n_lift + 1):
        hand.move_to(hand.base + np.array([0, 0, LIFT_M * i / n_lift]))
        pb.stepSimulation(physicsClientId=client)
    for _ in range(int(HOLD_S * steps)):
        pb.stepSimulation(physicsClientId=client)
    end = np.array(pb.getBasePositionAndOrientation(obj, physicsClientId=client)[0])
    held = end[2] - start[2] > 0.8 * LIFT_M and {0, 1} <= touching()
    return "held" if held else "dropped"


def _object_body(client, parts: list[np.ndarray], mass: float, physics: PhysicsSettings) -> int:
    shapes = [
        pb.createCollisionShape(pb.GEOM_MESH, vertices=p.tolist(), physicsClientId=client)
        for p in parts
    ]
    body = pb.createMultiBody(
        baseMass=mass,
        baseCollisionShapeIndex=shapes[0],
        linkMasses=[0.0] * (len(shapes) - 1),
        linkCollisionShapeIndices=shapes[1:],
        linkVisualShapeIndices=[-1] * (len(shapes) - 1),
        linkPositions=[[0, 0, 0]] * (len(shapes) - 1),
        linkOrientations=[[0, 0, 0, 1]] * (len(shapes) - 1),
        linkInertialFramePositions=[[0, 0, 0]] * (len(shapes) - 1),
        linkInertialFrameOrientations=[[0, 0, 0, 1]] * (len(shapes) - 1),
        linkParentIndices=[0] * (len(shapes) - 1),
        linkJointTypes=[pb.JOINT_FIXED] * (len(shapes) - 1),
        linkJointAxis=[[0, 0, 1]] * (len(shapes) - 1),
        physicsClientId=client,
    )
    for link in range(-1, len(shapes) - 1):
        pb.changeDynamics(
            body, link, lateralFriction=physics.object_lateral_friction,
            spinningFriction=physics.spinning_friction, physicsClientId=client,
        )  # fmt: skip
    return body


def measure(objects, views: int, per_class: int, samples: int, seed: int, cache: Path) -> dict:
    hand = HandGeometry()
    physics = PhysicsSettings()
    force = ControlSettings().gripper_force_n
    rows = []
    for obj in objects:
        mesh = load_mesh(obj)
        if skip_reason(mesh, hand) is not None:
            continue
        surfaces = {k: MeshSurface.from_trimesh(mesh, p) for k, p in LABELS.items()}
        client = pb.connect(pb.DIRECT)
        try:
            configure_physics(client, physics)
            body = _object_body(
                client, cached_parts(mesh, cache, obj.name), obj.mass_kg or 0.2, physics
            )
            floating = FloatingHand(client, hand, physics)
            digest = hashlib.sha256(obj.name.encode()).digest()
            for v in range(views):
                view_seed = [seed, int.from_bytes(digest[:4], "little"), v]
                grasps = candidates_of(mesh, view_seed, samples, hand)
                if not len(grasps):
                    continue
                labels = {
                    k: label_candidates(grasps, surfaces[k], hand, k, p) for k, p in LABELS.items()
                }
                rng = np.random.default_rng(view_seed)
                pick: set[int] = set()
                for k in LABELS:
                    for want in (True, False):
                        idx = np.flatnonzero(labels[k] == want)
                        pick.update(rng.permutation(idx)[:per_class].tolist())
                quats = quaternions_from_rotations(grasps.rotations)
                for i in sorted(pick):
                    outcome = trial(
                        client, floating, body, grasps.positions[i], quats[i], physics, force
                    )
                    rows.append(
                        {
                            "object": obj.name,
                            "view": v,
                            "width_m": float(grasps.widths[i]),
                            "outcome": outcome,
                            **{k: bool(labels[k][i]) for k in LABELS},
                        }
                    )
        finally:
            pb.disconnect(client)
    return {"trials": rows, "summary": summarize(rows)}


def _ci(values: np.ndarray, groups: np.ndarray, seed: int = 0) -> list[float] | None:
    """95% interval of the mean, resampling objects (trials of one object are not independent)."""
    names = np.unique(groups)
    if len(names) < 2:
        return None
    rng = np.random.default_rng(seed)
    by = {n: values[groups == n] for n in names}
    means = []
    for _ in range(2000):
        draw = rng.choice(names, len(names))
        vals = np.concatenate([by[n] for n in draw])
        means.append(vals.mean())
    return [float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))]


def summarize(rows: list[dict]) -> dict:
    held = np.array([r["outcome"] == "held" for r in rows])
    objs = np.array([r["object"] for r in rows])
    out = {"trials": len(rows), "held": int(held.sum()), "outcomes": {}}
    for r in rows:
        out["outcomes"][r["outcome"]] = out["outcomes"].get(r["outcome"], 0) + 1
    fits = np.array([r["outcome"] != "collision" for r in rows])
    for k in LABELS:
        lab = np.array([r[k] for r in rows])
        pos_fit, neg_fit = lab & fits, ~lab & fits
        out[k + "_hand_fits"] = {
            "positives": int(pos_fit.sum()),
            "positives_held": float(held[pos_fit].mean()) if pos_fit.any() else None,
            "positives_held_ci95": _ci(held[pos_fit].astype(float), objs[pos_fit]),
            "negatives": int(neg_fit.sum()),
            "negatives_not_held": float((~held[neg_fit]).mean()) if neg_fit.any() else None,
            "negatives_not_held_ci95": _ci((~held[neg_fit]).astype(float), objs[neg_fit]),
        }
        out[k] = {
            "positives": int(lab.sum()),
            "positives_held": float(held[lab].mean()) if lab.any() else None,
            "positives_held_ci95": _ci(held[lab].astype(float), objs[lab]),
            "negatives": int((~lab).sum()),
            "negatives_not_held": float((~held[~lab]).mean()) if (~lab).any() else None,
            "negatives_not_held_ci95": _ci((~held[~lab]).astype(float), objs[~lab]),
        }
    return out


def _fmt(ci: list[float] | None) -> str:
    return f"[{ci[0]:.3f}, {ci[1]:.3f}]" if ci else "[-]"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--objects", default="train", help="train, test, cad or names")
    ap.add_argument("--views", type=int, default=2)
    ap.add_argument("--per-class", type=int, default=6, help="candidates per class per view")
    ap.add_argument("--samples", type=int, default=60, help="candidate samples per view")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--limit", type=int, default=0, help="first N objects only (0: all)")
    ap.add_argument("--cache", help="folder for the V-HACD parts (default: a temporary one)")
    ap.add_argument("--json", help="write the trials and figures here")
    a = ap.parse_args(argv)
    objects = resolve_object_set(a.objects)[: a.limit or None]
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(a.cache or tmp)
        cache.mkdir(parents=True, exist_ok=True)
        doc = measure(objects, a.views, a.per_class, a.samples, a.seed, cache)
    doc["seconds"] = round(time.perf_counter() - t0, 1)
    doc["manifest"] = {"config": vars(a), **benchmark_fields()}
    s = doc["summary"]
    print(f"{s['trials']} trials, {s['held']} held; outcomes {s['outcomes']}")
    for k in [*LABELS, *(f"{k}_hand_fits" for k in LABELS)]:
        r = s[k]
        print(
            f"{k:20s} positives {r['positives']:5d} held {r['positives_held']:.3f} "
            f"{_fmt(r['positives_held_ci95'])}; negatives {r['negatives']:5d} not held "
            f"{r['negatives_not_held']:.3f} {_fmt(r['negatives_not_held_ci95'])}"
        )
    if a.json:
        write_atomic(Path(a.json), json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
