"""robosuite's scene model: the robot's text is made once and each scene's elements are
spliced into its slots. That must give exactly the text the whole element tree gives (the
way every model was written before), for every task's scene."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from adapters.robosuite.builder import VIEW_CAMERA, SceneModel, compose_robot
from adapters.robosuite.model_cache import ModelCache
from adapters.robosuite.settings import RobosuiteSettings
from harness.kernel.sim import AdapterConfig
from harness.tasks import TASKS
from harness.tasks.base import task_rng


def whole_tree_xml(model: SceneModel, template: str, scene) -> str:
    """The model's text built as one element tree and serialised at once (the oracle)."""
    root = ET.fromstring(template)
    world = root.find("worldbody")
    ET.SubElement(world, "light", {"pos": "0.5 0 1.5", "dir": "0 0 -1",
                                   "directional": "true"})
    ET.SubElement(world, "camera", {"name": VIEW_CAMERA, "pos": "0 0 1", "fovy": "60"})
    assets = root.find("asset")
    for body in scene.bodies:
        world.append(model._body_xml(body, assets))
    contact = root.find("contact")
    if contact is None:
        contact = ET.SubElement(root, "contact")
    for art in scene.articulations:
        world.append(model._articulation_xml(art, assets))
        for link in art.links:
            parent = art.name if link.parent == "base" else f"{art.name}/{link.parent}"
            ET.SubElement(contact, "exclude", {"body1": parent,
                                               "body2": f"{art.name}/{link.name}"})
    return ET.tostring(root, encoding="unicode")


@pytest.mark.parametrize("task_name", TASKS.names())
def test_scene_text_is_the_whole_trees(task_name):
    engine, config = RobosuiteSettings(), AdapterConfig()
    template = compose_robot(engine, config.gripper)
    model = SceneModel(engine, config.pad_torsion_length)
    task = TASKS.get(task_name)()
    for seed in (0, 1):
        scene = task.scene(task.sample(task_rng(task.name, seed, "reset")))
        assert model.xml(template, scene) == whole_tree_xml(model, template, scene)


def model_fields(model) -> dict:
    """Every array of a compiled MuJoCo model and of its option, visual and statistic
    structs: two models with equal fields simulate alike, bit for bit."""
    out = {}
    for owner, prefix in ((model, ""), (model.opt, "opt."), (model.vis, "vis."),
                          (model.stat, "stat.")):
        for name in dir(owner):
            if name.startswith("_"):
                continue
            try:
                value = getattr(owner, name)
            except Exception:  # noqa: BLE001 - a binding attribute that is not a field
                continue
            if isinstance(value, (np.ndarray, float, int)) and not isinstance(value, bool):
                out[prefix + name] = np.array(value)
    return out


@pytest.mark.parametrize("task_name", TASKS.names())
def test_a_cached_model_patched_for_a_scene_equals_its_fresh_compile(task_name):
    """The model cache (adapters/robosuite/model_cache.py) sets a reused model's body
    frames and masses: every field must be what compiling the scene's text gives."""
    import mujoco

    engine, config = RobosuiteSettings(), AdapterConfig()
    template = compose_robot(engine, config.gripper)
    texts = SceneModel(engine, config.pad_torsion_length)
    task, cache = TASKS.get(task_name)(), ModelCache(mujoco)
    for seed in range(6):
        xml = texts.xml(template, task.scene(task.sample(task_rng(task.name, seed, "reset"))))
        got = model_fields(cache.model(xml))
        want = model_fields(mujoco.MjModel.from_xml_string(xml))
        assert got.keys() == want.keys()
        assert not [k for k in want if not np.array_equal(got[k], want[k])]
    assert cache.patched >= 3  # every task's scenes share their pose-free text mostly
