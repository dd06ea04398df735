"""Between the harness's observation and an openpi server's dictionaries.

openpi's policy servers take a flat dict per inference and return {"actions": (H, D)}.
Which keys a server reads is set by its training config (LIBERO's: `observation/image`,
`observation/wrist_image`, `observation/state`, `prompt`), so each key here is a setting.
Two extra keys, `harness/episode` and `harness/observation`, carry the episode (task,
seed, chunk size) and the observation in the remote-base wire format: the harness's own
server needs them to serve its bases exactly; openpi's input transforms read only the keys
they know, and `harness_keys=false` leaves them out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import urlsplit

import numpy as np

from harness.bases.remote.wire import check_touch, encode_observation
from harness.kernel.geometry import quat_to_rotvec
from harness.kernel.types import ACTION_DIM, CAMERAS, Observation

EPISODE_KEY, OBSERVATION_KEY = "harness/episode", "harness/observation"
FORK_KEY, SESSION_KEY = "harness/fork", "harness/session"


def _state_fields(obs: Observation) -> dict[str, np.ndarray]:
    r = obs.robot
    return {"ee_position": np.asarray(r.ee_pose.p, dtype=float),
            "ee_quaternion": np.asarray(r.ee_pose.q, dtype=float),
            "ee_axis_angle": quat_to_rotvec(np.asarray(r.ee_pose.q, dtype=float)),
            "gripper_opening": np.array([r.gripper_opening], dtype=float),
            "gripper_command": np.array([r.gripper_command], dtype=float),
            "joint_positions": np.asarray(r.joint_positions, dtype=float)}


STATE_FIELDS = ("ee_position", "ee_quaternion", "ee_axis_angle", "gripper_opening",
                "gripper_command", "joint_positions")


@dataclass(frozen=True)
class OpenpiSettings:
    url: str = "ws://127.0.0.1:8000"  # openpi's serve_policy port; serve-base's default too
    api_key: str | None = None  # sent as "Authorization: Api-Key ..." (openpi's header)
    timeout_s: float = 10.0  # per inference, from sending the observation to the reply
    connect_timeout_s: float = 10.0  # to connect and receive the server's metadata
    prompt_key: str = "prompt"  # the task's instruction
    state_key: str = "observation/state"
    # the state vector, in order (LIBERO's 8: position, axis-angle, two gripper numbers)
    state: tuple[str, ...] = ("ee_position", "ee_axis_angle", "gripper_opening",
                              "gripper_command")
    # camera -> key; none by default: rendering costs more than the rest of a step, and the
    # harness's stand-in does not look (a pi0 server needs both)
    images: dict[str, str] = field(default_factory=dict)
    image_size: int = 224
    actions_key: str = "actions"
    # delta_ee = the first 7 numbers of each action row times this (a server trained on
    # normalised actions needs its scale here)
    action_scale: tuple[float, ...] = (1.0,) * ACTION_DIM
    harness_keys: bool = True
    # in harness/observation: the scene estimate and the tactile descriptors (m, z), which a
    # learned policy served by `harness serve-base base=policy` reads
    scene: bool = False
    touch: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        parts = urlsplit(self.url)
        if parts.scheme not in ("ws", "wss") or not parts.hostname:
            raise ValueError(f"openpi url must be ws://HOST:PORT or wss://..., got {self.url!r}")
        for key in ("timeout_s", "connect_timeout_s"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v <= 0:
                raise ValueError(f"openpi {key} must be a positive number of seconds, got {v!r}")
        state = tuple(self.state)
        bad = [s for s in state if s not in STATE_FIELDS]
        if bad or not state:
            raise ValueError(f"openpi state {list(state)!r}: each one of "
                             f"{', '.join(STATE_FIELDS)}, at least one")
        object.__setattr__(self, "state", state)  # Hydra gives lists
        images = dict(self.images)
        unknown = [c for c in images if c not in CAMERAS]
        if unknown:
            raise ValueError(f"openpi images {images!r}: cameras are {', '.join(CAMERAS)}")
        object.__setattr__(self, "images", images)
        scale = tuple(float(v) for v in self.action_scale)
        if len(scale) != ACTION_DIM or not all(math.isfinite(v) for v in scale):
            raise ValueError(f"openpi action_scale must be {ACTION_DIM} finite numbers, got "
                             f"{list(self.action_scale)!r}")
        object.__setattr__(self, "action_scale", scale)
        object.__setattr__(self, "touch", check_touch(self.touch, "openpi"))
        if isinstance(self.image_size, bool) or not isinstance(self.image_size, int) \
                or not 16 <= self.image_size <= 1024:
            raise ValueError(f"openpi image_size must be an integer in [16, 1024], got "
                             f"{self.image_size!r}")


def request(obs: Observation, s: OpenpiSettings, episode: dict[str, Any]) -> dict[str, Any]:
    """The dict sent for one inference."""
    fields = _state_fields(obs)
    out: dict[str, Any] = {s.prompt_key: str(obs.instruction),
                           s.state_key: np.concatenate([fields[f] for f in s.state])}
    for camera, key in s.images.items():
        out[key] = np.ascontiguousarray(obs.camera(camera, s.image_size, s.image_size),
                                        dtype=np.uint8)
    if s.harness_keys:
        out[EPISODE_KEY] = episode
        out[OBSERVATION_KEY] = encode_observation(obs, scene=s.scene, touch=s.touch)
    return out


def chunk_of(reply: Any, s: OpenpiSettings, chunk_size: int) -> np.ndarray:
    """(chunk_size, 7) delta_ee actions from a reply; ValueError saying what is wrong. A
    server's longer chunk (pi0's 50 steps) is cut to the run's chunk size."""
    if not isinstance(reply, dict) or s.actions_key not in reply:
        keys = sorted(map(str, reply)) if isinstance(reply, dict) else type(reply).__name__
        raise ValueError(f"expected a dict with {s.actions_key!r}, got {keys}")
    actions = np.asarray(reply[s.actions_key])
    if actions.dtype.kind not in "fiu" or actions.ndim != 2 or actions.shape[1] < ACTION_DIM \
            or len(actions) < chunk_size:
        raise ValueError(f"expected {s.actions_key!r} of shape (>= {chunk_size}, >= "
                         f"{ACTION_DIM}) numbers, got {actions.dtype} {actions.shape}")
    return actions[:chunk_size, :ACTION_DIM].astype(float) * np.array(s.action_scale)
