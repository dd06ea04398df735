"""The decision-time inputs: x_i (state), the candidate encoding, z_i (scale only).

x_i = [m_i (unless w/o State), proprioception, instruction embedding, execution progress
(step / horizon), base-action encoding, the scene estimate (unless use_scene=false)]. One
function builds it from raw arrays, so branch groups (recorded at collection) and
deployment (live observations) give the same vector.
Whether an earlier decision chose a residual is not an input: every branch group sits on the
base's own run, so it would be false in all training data, its weights never trained, and
its value at deployment an arbitrary shift of every score after the first intervention.
The paper's x_i has "visual-proprioceptive observations"; here the visual part is the
task's scene estimate (Observation.objects(), harness.tasks.perception: what the frozen
base believes too), not pixels: a CPU render per decision costs more than everything else
here (README: "ViTaR here").
"""

from __future__ import annotations

import zlib

import numpy as np

from harness.runtime.episode.branches import Decision
from harness.tasks import TASKS

INSTRUCTION_DIM = 16


def instruction_embedding(task: str) -> np.ndarray:
    """A fixed-size bag of hashed words of the task's instruction (a stand-in for a
    language embedding). Fixed size on purpose: registering a task must not change the
    input size of models trained on other tasks."""
    v = np.zeros(INSTRUCTION_DIM)
    for word in TASKS.get(task).instruction.lower().split():
        v[zlib.crc32(word.encode()) % INSTRUCTION_DIM] += 1.0
    return v / max(1.0, float(np.linalg.norm(v)))


def base_action_encoding(chunk: np.ndarray, gripper_now: float, bounds: np.ndarray
                         ) -> np.ndarray:
    """Mean and first action of the reference chunk in bound units (gripper as the change
    it asks for)."""
    a = np.array(chunk, dtype=float)
    a[:, 6] = a[:, 6] - gripper_now
    return np.concatenate([a.mean(axis=0) / bounds, a[0] / bounds])


def state_vector(m: np.ndarray, proprio: np.ndarray, task: str, step: int, horizon: int,
                 chunk: np.ndarray, gripper_now: float, bounds: np.ndarray,
                 use_m: bool = True, scene: np.ndarray | None = None) -> np.ndarray:
    parts = [np.asarray(m, dtype=float)] if use_m else []
    parts += [np.asarray(proprio, dtype=float), instruction_embedding(task),
              [step / max(1, horizon)],
              base_action_encoding(chunk, gripper_now, bounds)]
    if scene is not None:
        parts.append(np.asarray(scene, dtype=float))
    return np.concatenate(parts).astype(np.float32)


def decision_vector(d: Decision, task: str, bounds: np.ndarray, use_m: bool = True,
                    use_scene: bool = False) -> np.ndarray:
    """x_i of a recorded decision (a branch group's, or a protocol's decision state)."""
    if use_scene and not d.scene:
        raise ValueError("this decision was recorded without the scene estimate (branch "
                         "groups from before it was recorded): collect them again, or "
                         "set use_scene=false")
    return state_vector(np.array(d.m), np.array(d.proprio), task, d.step, d.horizon,
                        np.array(d.base_chunk), d.gripper_command, bounds, use_m,
                        np.array(d.scene) if use_scene else None)


def candidate_vectors(residuals: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """(1 + K, 8): [is_base, d / bounds] for the base and each residual."""
    base = np.concatenate([[1.0], np.zeros(7)])
    rows = [base] + [np.concatenate([[0.0], d / bounds]) for d in residuals]
    return np.array(rows, dtype=np.float32)
