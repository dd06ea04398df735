"""Compiled MuJoCo models reused across scenes that differ only in where their bodies are.

Compiling a scene's MJCF costs 12-16 ms (most of it the robot), a sixth of a short
episode. Scenes of one task mostly differ only in body poses and an object's mass (the
randomisation), and both are model data MuJoCo lets a program set:

- a pose: `body_pos`, `body_quat`, and a free joint's `qpos0` and `qpos_spring`;
- a free body's mass: its inertials (`body_mass`, `body_inertia`, `body_ipos`,
  `body_iquat`, and its geoms' bounding boxes, kept in that frame), taken from a compile
  of that body alone (about 1 ms: the same compiler
  code on the same numbers), and `stat.meanmass`, the compiler's mean over bodies;
- then `mj_setConst` for what depends on them (`dof_M0`, subtree masses, the inverse
  weights the constraint solver regularises with, the camera and light offsets).

So each model is compiled once per *pose-free* text (the MJCF without any body's pos and
quat or any geom's mass) and patched for the next scene with the same text. The patched
model equals a fresh compile field for field, bit for bit (tests/test_robosuite_scene.py),
so episodes are unchanged. Anything else that differs between scenes (a size, a friction)
changes the pose-free text, and that scene compiles afresh.
"""

from __future__ import annotations

import math
import re
from collections import OrderedDict
from typing import Any

import numpy as np

# A body element's opening as builder.py writes it: name, then pos, then quat (w x y z).
_BODY_FRAME = re.compile(r'(<body name="([^"]+)") pos="([^"]*)" quat="([^"]*)"')
_GEOM_MASS = re.compile(r'(<geom [^>]*?) mass="[^"]*"')
# A free body, whole (scene bodies are not nested, builder.py), and the compiler's options.
_FREE_BODY = re.compile(r'<body name="([^"]+)"[^>]*><freejoint .*?</body>')
_COMPILER = re.compile(r"<compiler [^>]*/>")


def pose_free(xml: str) -> str:
    """The model text without any body's pos and quat or any geom's mass: equal for scenes
    that differ only in where their bodies are and what their objects weigh."""
    return _GEOM_MASS.sub(r"\1", _BODY_FRAME.sub(r"\1", xml))


def body_frames(xml: str) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Each body's (name, pos, quat w x y z) as MuJoCo's compiler reads them: the text's
    numbers parsed as doubles (strtod and float() round alike), the quaternion normalised
    in the compiler's order of operations."""
    out = []
    for _, name, pos, quat in _BODY_FRAME.findall(xml):
        q = [float(v) for v in quat.split()]
        norm = math.sqrt(sum(v * v for v in q))
        out.append((name, np.array([float(v) for v in pos.split()]),
                    np.array([v / norm for v in q])))
    return out


class ModelCache:
    """Compiled models by pose-free text, the most recently used `size` of them."""

    def __init__(self, mujoco: Any, size: int = 8) -> None:
        self._mj, self._size = mujoco, size
        self._models: OrderedDict[str, Any] = OrderedDict()
        self.compiled = self.patched = 0  # counters, for the benchmark and the tests

    def model(self, xml: str) -> Any:
        """A model equal to MjModel.from_xml_string(xml): compiled, or a cached one of the
        same pose-free text with this scene's body frames set."""
        key = pose_free(xml)
        model = self._models.get(key)
        if model is None:
            model = self._mj.MjModel.from_xml_string(xml)
            self._models[key] = model
            if len(self._models) > self._size:
                self._models.popitem(last=False)
            self.compiled += 1
            return model
        self._models.move_to_end(key)
        self._set_frames(model, xml)
        self.patched += 1
        return model

    def _set_frames(self, model: Any, xml: str) -> None:
        mj = self._mj
        self._set_inertials(model, xml)
        for name, pos, quat in body_frames(xml):
            body = model.body(name)
            model.body_pos[body.id] = pos
            model.body_quat[body.id] = quat
            if model.body_jntnum[body.id] and \
                    model.jnt_type[model.body_jntadr[body.id]] == mj.mjtJoint.mjJNT_FREE:
                adr = model.jnt_qposadr[model.body_jntadr[body.id]]
                model.qpos0[adr:adr + 7] = np.concatenate([pos, quat])
                model.qpos_spring[adr:adr + 7] = model.qpos0[adr:adr + 7]
        # the constants of the qpos0 configuration, on scratch data (a fresh MjData is
        # made for the episode afterwards, as after a compile)
        mj.mj_setConst(model, mj.MjData(model))

    def _set_inertials(self, model: Any, xml: str) -> None:
        compiler = _COMPILER.search(xml)
        options = compiler.group(0) if compiler else ""
        for match in _FREE_BODY.finditer(xml):
            alone = self._mj.MjModel.from_xml_string(
                f"<mujoco>{options}<worldbody>{match.group(0)}</worldbody></mujoco>")
            src, dst = alone.body(match.group(1)).id, model.body(match.group(1)).id
            for field in ("body_mass", "body_inertia", "body_ipos", "body_iquat"):
                getattr(model, field)[dst] = getattr(alone, field)[src]
            # its geoms' bounding-volume tree is kept in its inertial frame
            a, n = model.body_bvhadr[dst], model.body_bvhnum[dst]
            b = alone.body_bvhadr[src]
            model.bvh_aabb[a:a + n] = alone.bvh_aabb[b:b + n]
        # the compiler's statistic, over bodies 1.. in order
        model.stat.meanmass = sum(float(m) for m in model.body_mass[1:]) / (model.nbody - 1)
