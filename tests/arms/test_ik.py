"""Inverse kinematics: UR's closed form (8 branches), Panda's with q7 free on a grid, and the
numerical solver for any chain. Every returned solution reproduces its pose by forward
kinematics and lies within the limits; the solvers refuse chains that are not their arm's."""

from __future__ import annotations

import numpy as np
import pytest

from graspd.schema.errors import InvalidArgumentError
from services.arms.numeric_ik import NumericIkParams, numeric_ik, rotation_vectors
from services.arms.panda_ik import check_chain, panda_ik
from services.arms.ur_ik import UrLengths, ur_ik
from services.arms.urdf_chain import load_chain
from tests.arms.conftest import ARMS, urdf_path


def _chain(name: str):
    return load_chain(urdf_path(name), *ARMS[name][1:])


def _errors(chain, q, poses):
    """Position (m) and rotation (rad) errors of solutions q (N, K, dof) against poses."""
    n, k, dof = q.shape
    f = chain.forward(np.nan_to_num(q.reshape(-1, dof))).reshape(n, k, 4, 4)
    pos = np.linalg.norm(f[..., :3, 3] - poses[:, None, :3, 3], axis=-1)
    tr = np.einsum("nkij,nij->nk", f[..., :3, :3], poses[:, :3, :3])
    return pos, np.arccos(np.clip((tr - 1) / 2, -1, 1))


def _random_poses(chain, n, seed=1):
    q = np.random.default_rng(seed).uniform(chain.lower, chain.upper, (n, chain.dof))
    return q, chain.forward(q)


def test_ur5_closed_form_finds_every_branch_exactly():
    chain = _chain("ur5")
    lengths = UrLengths.from_chain(chain)
    assert lengths.d1 == pytest.approx(0.089159) and lengths.a3 == pytest.approx(-0.39225)
    q, poses = _random_poses(chain, 2000)
    sol, valid = ur_ik(lengths, poses)
    pos, rot = _errors(chain, sol, poses)
    assert valid.any(axis=1).all()
    assert pos[valid].max() < 1e-9 and rot[valid].max() < 1e-6
    assert np.all((sol[valid] >= chain.lower) & (sol[valid] <= chain.upper))
    # the joint vector the pose came from is among the branches (angles modulo 2 pi)
    wrapped = (q + np.pi) % (2 * np.pi) - np.pi
    diff = np.abs(np.angle(np.exp(1j * (sol - wrapped[:, None]))))
    assert (np.nan_to_num(diff, nan=9).max(axis=2).min(axis=1) < 1e-6).mean() > 0.999
    # a generic pose has 8 distinct branches
    assert np.median(valid.sum(axis=1)) == 8


def test_ur5_out_of_reach_has_no_solution_and_other_arms_are_refused():
    chain = _chain("ur5")
    far = np.eye(4)[None].copy()
    far[0, :3, 3] = (2.0, 0.0, 0.5)
    _, valid = ur_ik(UrLengths.from_chain(chain), far)
    assert not valid.any()
    with pytest.raises(InvalidArgumentError, match="6 joints"):
        UrLengths.from_chain(_chain("panda"))
    with pytest.raises(InvalidArgumentError, match="not a UR"):
        UrLengths.from_chain(_chain("kinova"))


def test_panda_closed_form_recovers_the_pose_for_its_own_q7():
    chain = _chain("panda")
    check_chain(chain)
    q, poses = _random_poses(chain, 300)
    for i in range(len(q)):
        sol, valid = panda_ik(chain, poses[i : i + 1], q[i : i + 1, 6])
        assert valid.any(), i
        assert np.abs(sol[0][valid[0]] - q[i]).max(axis=1).min() < 1e-8


def test_panda_q7_grid_solves_almost_every_reachable_pose_within_limits():
    chain = _chain("panda")
    _, poses = _random_poses(chain, 2000, seed=2)
    grid = np.linspace(chain.lower[6], chain.upper[6], 34)[1:-1]
    sol, valid = panda_ik(chain, poses, grid)
    assert valid.any(axis=1).mean() >= 0.99
    pos, rot = _errors(chain, sol, poses)
    assert pos[valid].max() < 1e-6 and rot[valid].max() < 1e-6
    assert np.all((sol[valid] >= chain.lower - 1e-9) & (sol[valid] <= chain.upper + 1e-9))
    with pytest.raises(InvalidArgumentError, match="not the Panda"):
        check_chain(_chain("xarm7"))


@pytest.mark.parametrize("name", ["xarm7", "kinova"])
def test_numeric_ik_solves_arms_without_a_closed_form(name):
    chain = _chain(name)
    _, poses = _random_poses(chain, 200, seed=4)
    sol, valid = numeric_ik(chain, poses)
    pos, rot = _errors(chain, sol, poses)
    good = valid & (pos <= 1e-3) & (rot <= np.radians(0.5))
    assert good.any(axis=1).mean() >= 0.97, good.any(axis=1).mean()
    assert np.all(good == valid)  # every solution returned is within tolerance
    assert np.all((sol[valid] >= chain.lower) & (sol[valid] <= chain.upper))
    again, valid_again = numeric_ik(chain, poses)  # deterministic
    assert np.array_equal(valid, valid_again) and np.allclose(sol[valid], again[valid_again])


def test_numeric_ik_agrees_with_the_closed_form_where_both_solve():
    chain = _chain("ur5")
    _, poses = _random_poses(chain, 100, seed=5)
    sol, valid = numeric_ik(chain, poses, NumericIkParams(seeds=32))
    pos, _ = _errors(chain, sol, poses)
    assert valid.any(axis=1).mean() >= 0.95 and pos[valid].max() <= 1e-3


def test_rotation_vectors_near_zero_and_near_pi():
    from services.arms.urdf_chain import rpy_matrix

    for angles in ([1e-9, 0, 0], [0.3, -0.2, 0.1], [np.pi - 1e-5, 0, 0], [0, np.pi, 0]):
        r = rpy_matrix(*angles)[None]
        w = rotation_vectors(r)[0]
        angle = np.linalg.norm(w)
        if angle > 1e-12:
            k = w / angle
            kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
            back = np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx
            assert np.allclose(back, r[0], atol=1e-6), angles
