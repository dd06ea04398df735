"""The tactile Panda: the Franka model a simulator package ships, made tactile the same way
for every adapter (PyBullet from pybullet_data's URDF, SAPIEN from ManiSkill3's).

Changes to the shipped file, each for the tactile contract:
- every finger collision shape is replaced by one box pad (the gel), so every finger
  contact is a pad contact and the pad frame is exact (geometry in harness/kernel/robot.py);
- the finger mimic is dropped: both fingers run the common gripper servo themselves;
- both fingers get the same inertia in every engine (0.1 kg, a small block's inertia),
  so the common servo has the same dynamics everywhere (ManiSkill3's 15 g fingers make an
  explicit 2000 N/m servo unstable at 240 Hz; pybullet_data's 0.1 kg m^2 makes it sluggish);
- optionally a `harness_grasp` link is added at the grasp point (0.105 m down the hand);
- options for one source's quirks (its soft-contact block, heavy visual meshes);
- mesh paths are made absolute, so the generated file can live in a cache folder.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
from pathlib import Path

from harness.kernel.robot import GRASP_IN_HAND, PAD_HALF_LENGTH, PAD_HALF_WIDTH, PAD_THICKNESS

FINGER_JOINT_Z = 0.0584  # finger joints sit this far down the hand's z
PAD_CENTRE_Z_IN_FINGER = GRASP_IN_HAND - FINGER_JOINT_Z


def _pad_block(side_sign: float) -> str:
    y = side_sign * PAD_THICKNESS / 2.0  # the gel grows away from the grasp centre
    size = f"{2 * PAD_HALF_WIDTH} {PAD_THICKNESS} {2 * PAD_HALF_LENGTH}"
    return (f'<collision name="gel_pad"><origin rpy="0 0 0" xyz="0 {y:.5f} '
            f'{PAD_CENTRE_Z_IN_FINGER:.5f}"/><geometry><box size="{size}"/></geometry>'
            f'</collision>')


FINGER_INERTIAL = ('<inertial><origin rpy="0 0 0" xyz="0 0 0.02"/><mass value="0.1"/>'
                   '<inertia ixx="2e-5" ixy="0" ixz="0" iyy="2e-5" iyz="0" izz="2e-5"/>'
                   '</inertial>')


def _rewrite_finger(text: str, link: str, side_sign: float) -> str:
    start = text.index(f'<link name="{link}">')
    end = text.index("</link>", start) + len("</link>")
    block = text[start:end]
    block = re.sub(r"<contact>.*?</contact>", "", block, flags=re.S)
    block = re.sub(r"<!--.*?-->", "", block, flags=re.S)
    block = re.sub(r"<collision>.*?</collision>", "", block, flags=re.S)
    block = re.sub(r"<inertial>.*?</inertial>", "", block, flags=re.S)
    block = block.replace("</link>", FINGER_INERTIAL + _pad_block(side_sign) + "</link>")
    return text[:start] + block + text[end:]


def tactile_panda_urdf(source: Path, mesh_dir_ref: str, tag: str, *, grasp_link: bool = False,
                       visual_from_collision: bool = False) -> str:
    """Write (once per content) the tactile Panda made from `source`; return its path.

    mesh_dir_ref is how the source refers to its mesh folder (e.g. "package://meshes/"),
    replaced by the absolute folder next to the source file.
    """
    text = source.read_text()
    if visual_from_collision:
        text = text.replace(f"{mesh_dir_ref}visual/", f"{mesh_dir_ref}collision/")
    abs_dir = (source.parent / mesh_dir_ref.split("://")[-1]).resolve()
    text = text.replace(mesh_dir_ref, f"{abs_dir}/")
    text = _rewrite_finger(text, "panda_leftfinger", +1.0)
    text = _rewrite_finger(text, "panda_rightfinger", -1.0)
    text = re.sub(r'<mimic [^>]*/>', "", text)
    if grasp_link:
        text = text.replace("</robot>", (
            '<link name="harness_grasp"/><joint name="harness_grasp_joint" type="fixed">'
            f'<origin rpy="0 0 0" xyz="0 0 {GRASP_IN_HAND}"/><parent link="panda_hand"/>'
            '<child link="harness_grasp"/></joint></robot>'))
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    out_dir = Path(os.environ.get("HARNESS_CACHE", Path(tempfile.gettempdir()) / "harness-cache"))
    out = out_dir / f"panda_tactile_{tag}_{digest}.urdf"
    if not out.exists():
        out_dir.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        os.replace(tmp, out)  # atomic: parallel workers may race to write it
    return str(out)
