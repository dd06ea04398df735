"""The Panda model for PyBullet, made from the URDF that pybullet_data ships.

Changes to the shipped file, each for the tactile contract:
- each finger's collision mesh is replaced by a box pad (the gel), so every finger contact
  is a pad contact and the pad frame is exact (see adapters/base.py for its geometry);
- the fingers' inertia (0.1 kg m^2 in the shipped file, which makes a 0.1 kg finger
  sluggish and unstable under a force servo) is set to that of a small block;
- the fingers' soft-contact block is dropped: friction and contact softness are set by
  the adapter from its config, so they are the same for every body;
- mesh paths are made absolute, so the generated file can live outside pybullet_data;
- by default the visuals are the (convex) collision meshes: the detailed visual meshes are
  9 MB of OBJ that PyBullet re-parses at every episode's clean rebuild (60 ms against
  10 ms), for camera images that a policy sees at 128 px anyway.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
from pathlib import Path

from adapters.base import PAD_HALF_LENGTH, PAD_HALF_WIDTH, PAD_THICKNESS

# The grasp frame is 0.105 m down the hand's z; the finger joints sit at 0.0584.
PAD_CENTRE_Z_IN_FINGER = 0.105 - 0.0584


def _pad_block(side_sign: float) -> str:
    y = side_sign * PAD_THICKNESS / 2.0  # the gel grows away from the grasp centre
    size = f"{2 * PAD_HALF_WIDTH} {PAD_THICKNESS} {2 * PAD_HALF_LENGTH}"
    return (f'<collision><origin rpy="0 0 0" xyz="0 {y:.5f} {PAD_CENTRE_Z_IN_FINGER:.5f}"/>'
            f'<geometry><box size="{size}"/></geometry></collision>')


def _rewrite_finger(text: str, link: str, side_sign: float) -> str:
    start = text.index(f'<link name="{link}">')
    end = text.index("</link>", start) + len("</link>")
    block = text[start:end]
    block = re.sub(r"<contact>.*?</contact>", "", block, flags=re.S)
    block = re.sub(r"<collision>.*?</collision>", _pad_block(side_sign), block, flags=re.S)
    block = re.sub(r'<inertia [^>]*/>',
                   '<inertia ixx="2e-5" ixy="0" ixz="0" iyy="2e-5" iyz="0" izz="2e-5"/>', block)
    return text[:start] + block + text[end:]


def panda_urdf_path(detailed_visuals: bool = False) -> str:
    """Write (once per content) the tactile Panda URDF and return its path."""
    import pybullet_data

    src_dir = Path(pybullet_data.getDataPath()) / "franka_panda"
    text = (src_dir / "panda.urdf").read_text()
    if not detailed_visuals:
        text = text.replace("package://meshes/visual/", "package://meshes/collision/")
    text = text.replace("package://meshes/", f"{src_dir / 'meshes'}/")
    text = _rewrite_finger(text, "panda_leftfinger", +1.0)
    text = _rewrite_finger(text, "panda_rightfinger", -1.0)
    text = text.replace('<mimic joint="panda_finger_joint1"/>', "")
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    out_dir = Path(os.environ.get("HARNESS_CACHE", Path(tempfile.gettempdir()) / "harness-cache"))
    out = out_dir / f"panda_tactile_{digest}.urdf"
    if not out.exists():
        out_dir.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        os.replace(tmp, out)  # atomic: parallel workers may race to write it
    return str(out)
