"""MuJoCo engine settings (`sim.engine.<key>=...`); the defaults are the tuned ones, each
with the measurement that chose it."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RobosuiteSettings:
    physics_hz: float = 500.0  # robosuite's 2 ms step
    arm_kp: float = 4.0e4  # N m/rad: the joint servos settle within a 50 ms control step
    arm_kd: float = 500.0
    solver_iterations: int = 50
    noslip_iterations: int = 5
    # MuJoCo's default contacts (20 ms) are far softer than the other engines': a can turned
    # in the hand rolled and slid out of the pads (expert 66/100 on lift_can). 4 ms, two
    # time steps, is the stiffest stable value (expert ~81% on 16 seeds).
    pad_contact_timeconst: float = 0.004
    setpoint_ramp: float = 0.5  # fraction of the control period the arm set-point ramps over
    impratio: float = 1.0  # MuJoCo's default; 10 recovered only 2 of 14 failed lift_can seeds
    # MuJoCo's torsional friction is a soft constraint that creeps under a steady torque: a
    # can turned upright in the hand kept pivoting about the pad normal (lift_can expert
    # 86/100, 11 of its 14 failures at the horizon, nearly upright). Twice the common
    # torsion length gives 96/100 (three times: 100/100 but the reference falls to 11/100).
    torsion_scale: float = 2.0
