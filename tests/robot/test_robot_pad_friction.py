"""The finger pads' friction: a robot service flag that reaches the pads in pybullet."""

from __future__ import annotations

import pybullet as pb
import pytest

from services.robot.__main__ import main as robot_main
from services.robot.api import RobotSettings, sim_settings_for
from services.robot.settings import PhysicsSettings
from services.robot.sim import RobotSim


def pad_frictions(sim: RobotSim) -> list[float]:
    robot = sim.world.robot
    return [
        pb.getDynamicsInfo(robot.body, link, physicsClientId=sim.client)[1] for link in robot.pads
    ]


def test_the_flag_sets_the_pads_lateral_friction_and_nothing_else():
    default = sim_settings_for(RobotSettings())
    assert default.physics == PhysicsSettings()
    assert RobotSettings().pad_friction == PhysicsSettings().finger_lateral_friction
    asked = sim_settings_for(RobotSettings(pad_friction=1.25))
    assert asked.physics == PhysicsSettings(finger_lateral_friction=1.25)
    with RobotSim(asked) as sim:
        frictions = pad_frictions(sim)
        assert len(frictions) == 2 and frictions == pytest.approx([1.25, 1.25])
        finger_bars = [
            pb.getDynamicsInfo(sim.world.robot.body, link - 1, physicsClientId=sim.client)[1]
            for link in sim.world.robot.pads
        ]
        assert all(f != pytest.approx(1.25) for f in finger_bars)


@pytest.mark.parametrize("value", ["0", "-1", "11"])
def test_a_pad_friction_out_of_range_is_refused_with_the_flag_named(capsys, value):
    assert robot_main(["--pad-friction", value]) == 2
    assert "--pad-friction:" in capsys.readouterr().err
