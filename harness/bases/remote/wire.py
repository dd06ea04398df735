"""The wire format of `base=remote`: a frozen base served by another process over HTTP/JSON,
the way VLA projects ship their deploy servers (observation in, action chunk out).

Protocol version 1. Every request and reply body is a JSON object; errors are a non-2xx
status with {"error": "<message>"} (the harness shows the message).

    GET  /health                     -> {"name": str, "version": str, "protocol": 1}
    POST /reset  {"task": str, "instruction": str, "horizon": int, "seed": int,
                  "chunk_size": int}  -> {"session": str}
    POST /act    {"session": str, "observation": OBSERVATION}
                                      -> {"actions": [[7 numbers] x chunk_size]}
    POST /fork   {"session": str}     -> {"session": str}   (an independent copy)
    POST /close  {"session": str}     -> {"closed": bool}   (unknown sessions: false)

OBSERVATION (what a real robot gives a camera-driven policy; never touch or contacts):

    {"step": int,                      # policy steps since the hand-over (0 = first act)
     "instruction": str,
     "robot": {"ee_position": [x, y, z],          # m, world frame, as perceived
               "ee_quaternion": [x, y, z, w],     # grasp frame, z along the approach
               "gripper_opening": float,          # m per finger
               "gripper_command": float,          # m per finger, the last command
               "joint_positions": [7 floats]},    # rad
     "proprio": [9 floats],            # ee_position, ee_quaternion, opening, command
     "images": {"head": "<base64 PNG>", "wrist": "<base64 PNG>"},  # only those asked for
     "objects": [floats],              # the scene estimate's vector (base.scene=true)
     "tactile": {"m": [21], "z": [45]}}  # both pads' descriptors asked for (base.touch)

A scripted VLA stand-in reads none of the last two; a learned policy served as the base
(`harness serve-base base=policy`) reads the scene estimate and the marker descriptor m,
as it does in-process.

An action is delta_ee: dx dy dz (m), drx dry drz (rad, world-frame rotation vector), and
the absolute gripper opening per finger (m, 0 = closed, 0.039 = open). The harness clips
every action to its safety limits before executing it; a non-finite number (NaN, as
Python's json writes it) ends the episode as "invalid_action", as it would in-process.

Sessions: /reset starts one per episode; /fork copies one in its current state (the
harness's restored-state branches continue the base from a decision point once per
branch, so a server must be able to copy its policy state: the action history, a chunk
queue, a recurrent state). `seed` is the episode seed: a real VLA ignores it; the scripted
stand-in (harness.bases.remote.server) rebuilds the same scene from it to simulate its
perception. Floats are written with repr, so float64 values cross the wire exactly.
"""

from __future__ import annotations

import base64
import math
from typing import Any

import numpy as np

from harness.kernel.geometry import Pose
from harness.kernel.types import ACTION_DIM, Observation, RobotState

PROTOCOL_VERSION = 1


class RemoteBaseError(RuntimeError):
    """The remote base failed: unreachable, too slow, or answering outside the protocol."""


# ------------------------------------------------------------------ observation
def episode_request(info: Any, seed: int, chunk_size: int) -> dict[str, Any]:
    """What starts a session (/reset's body; openpi's `harness/episode`): the episode's
    facts (`info`: the EpisodeInfo every method is told) and its seed."""
    return {"task": info.task, "instruction": info.instruction, "horizon": int(info.horizon),
            "seed": int(seed), "chunk_size": int(chunk_size)}


TOUCH = ("m", "z")  # the tactile descriptors an observation may carry


def check_touch(touch: Any, who: str) -> tuple[str, ...]:
    """A client's `touch` setting as a tuple; ValueError naming it unless each entry is one
    of TOUCH, at most once."""
    out = tuple(touch)
    if any(t not in TOUCH for t in out) or len(set(out)) != len(out):
        raise ValueError(f"{who} touch {list(out)!r}: each one of {', '.join(TOUCH)}, at "
                         f"most once")
    return out


def encode_observation(obs: Observation, cameras: tuple[str, ...] = (), width: int = 224,
                       height: int = 224, scene: bool = False,
                       touch: tuple[str, ...] = ()) -> dict[str, Any]:
    """The JSON observation of `obs`, with PNG images of the named cameras, and the scene
    estimate and the tactile descriptors when asked."""
    r = obs.robot
    out: dict[str, Any] = {
        "step": int(obs.step), "instruction": str(obs.instruction),
        "robot": {"ee_position": _floats(r.ee_pose.p), "ee_quaternion": _floats(r.ee_pose.q),
                  "gripper_opening": float(r.gripper_opening),
                  "gripper_command": float(r.gripper_command),
                  "joint_positions": _floats(r.joint_positions)},
        "proprio": _floats(obs.proprio()),
    }
    if cameras:
        out["images"] = {name: encode_png(obs.camera(name, width, height)) for name in cameras}
    if scene:
        out["objects"] = _floats(obs.objects())
    if touch:
        out["tactile"] = {k: _floats(getattr(obs.tactile, k)) for k in touch}
    return out


class _SentEstimate:
    """The scene estimate as it crossed the wire: its vector (what Observation.objects()
    returns)."""

    def __init__(self, vector: np.ndarray) -> None:
        self._vector = vector

    def vector(self) -> np.ndarray:
        return self._vector.copy()


class SentTactile:
    """The tactile descriptors that crossed the wire; reading one that was not sent says
    which to send."""

    def __init__(self, values: dict[str, np.ndarray]) -> None:
        self._values = values

    def __getattr__(self, name: str) -> np.ndarray:
        if name.startswith("_"):
            raise AttributeError(name)
        if name not in self._values:
            raise ValueError(f"the observation carries no tactile {name!r}: the client sends "
                             f"{sorted(self._values) or 'none'} (base.touch=[m,z] sends both)")
        return self._values[name].copy()


def decode_observation(raw: Any) -> Observation:
    """An Observation with what a JSON observation carries (robot state, step,
    instruction; no renderer, no tactile reading, no contacts). Raises ValueError naming
    the bad field."""
    if not isinstance(raw, dict):
        raise ValueError(f"observation must be a JSON object, got {type(raw).__name__}")
    robot = _field(raw, "robot", dict, "observation")
    ee = Pose(_vector(robot, "ee_position", 3), _vector(robot, "ee_quaternion", 4))
    # The harness's quaternion is already unit; Pose normalises it again, which may move
    # its last bit, and a served episode must be bit-identical to an in-process one.
    object.__setattr__(ee, "q", np.array(_vector(robot, "ee_quaternion", 4), dtype=float))
    state = RobotState(joint_positions=np.array(_vector(robot, "joint_positions", 7)),
                       ee_pose=ee, gripper_opening=_number(robot, "gripper_opening"),
                       gripper_command=_number(robot, "gripper_command"), pad_poses={})
    step = _field(raw, "step", int, "observation")
    extra: dict[str, Any] = {}
    if "objects" in raw:
        vector = np.array(_list(raw, "objects"), dtype=float)
        extra["_estimate"] = lambda: _SentEstimate(vector)
    if "tactile" in raw:
        sent = _field(raw, "tactile", dict, "observation")
        bad = sorted(set(sent) - set(TOUCH))
        if bad:
            raise ValueError(f"observation tactile has {bad}; valid: {', '.join(TOUCH)}")
        extra["tactile"] = SentTactile({k: np.array(_list(sent, k), dtype=float)
                                        for k in sent})
    return Observation(step=step, instruction=_field(raw, "instruction", str, "observation"),
                       robot=state, contacts={}, **extra)


# ------------------------------------------------------------------ action chunk
def parse_chunk(reply: Any, chunk_size: int) -> np.ndarray:
    """The (chunk_size, 7) chunk of an /act reply; ValueError saying what is wrong."""
    expected = f"{{'actions': {chunk_size} rows of {ACTION_DIM} numbers}}"
    if not isinstance(reply, dict) or "actions" not in reply:
        keys = sorted(reply) if isinstance(reply, dict) else type(reply).__name__
        raise ValueError(f"expected {expected}, got {keys}")
    rows = reply["actions"]
    if not isinstance(rows, list) or len(rows) != chunk_size:
        got = f"{len(rows)} rows" if isinstance(rows, list) else type(rows).__name__
        raise ValueError(f"expected {expected}, got {got}")
    for i, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != ACTION_DIM:
            got = f"{len(row)} entries" if isinstance(row, list) else type(row).__name__
            raise ValueError(f"expected {expected}; row {i} has {got}")
        bad = [v for v in row if isinstance(v, bool) or not isinstance(v, (int, float))]
        if bad:
            raise ValueError(f"expected {expected}; row {i} holds non-numbers {bad!r}")
    return np.array(rows, dtype=float)


def encode_chunk(chunk: np.ndarray) -> dict[str, Any]:
    return {"actions": [_floats(row) for row in np.asarray(chunk, dtype=float)]}


# ------------------------------------------------------------------ images
def encode_png(rgb: np.ndarray) -> str:
    """An RGB uint8 (H, W, 3) image as base64 PNG (lossless, so a server sees the render)."""
    import cv2  # the tactile model's image library; only loaded when cameras are sent

    ok, png = cv2.imencode(".png", cv2.cvtColor(np.ascontiguousarray(rgb, dtype=np.uint8),
                                                cv2.COLOR_RGB2BGR))
    if not ok:
        raise RuntimeError(f"PNG encoding failed for an image of shape {np.shape(rgb)}")
    return base64.b64encode(png.tobytes()).decode("ascii")


def decode_png(text: str) -> np.ndarray:
    """The RGB uint8 image of a base64 PNG (for servers written in Python)."""
    import cv2

    bgr = cv2.imdecode(np.frombuffer(base64.b64decode(text), np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError("not a PNG image")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


# ------------------------------------------------------------------ field checks
def _floats(a: Any) -> list[float]:
    return [float(v) for v in np.asarray(a, dtype=float).reshape(-1)]


def _field(raw: dict, key: str, kind: type, where: str) -> Any:
    if key not in raw:
        raise ValueError(f"{where} is missing {key!r}")
    value = raw[key]
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise ValueError(f"{where} {key!r} must be {kind.__name__}, got {value!r}")
    return value


def _number(raw: dict, key: str) -> float:
    value = raw.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value):
        raise ValueError(f"robot {key!r} must be a finite number, got {value!r}")
    return float(value)


def _list(raw: dict, key: str) -> list[float]:
    value = raw.get(key)
    if not isinstance(value, list) or not all(
            not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)
            for v in value):
        raise ValueError(f"{key!r} must be a list of finite numbers, got {value!r}"[:300])
    return [float(v) for v in value]


def _vector(raw: dict, key: str, n: int) -> list[float]:
    value = raw.get(key)
    if not isinstance(value, list) or len(value) != n:
        raise ValueError(f"robot {key!r} must be a list of {n} numbers, got {value!r}")
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"robot {key!r} must hold finite numbers, got {value!r}")
    return [float(v) for v in value]
