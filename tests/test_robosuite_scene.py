"""robosuite's scene model: the robot's text is made once and each scene's elements are
spliced into its slots. That must give exactly the text the whole element tree gives (the
way every model was written before), for every task's scene."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest

from adapters.robosuite.builder import VIEW_CAMERA, SceneModel, compose_robot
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
