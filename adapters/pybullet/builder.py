"""Building a scene in PyBullet: the tactile Panda and the scene description's bodies and
articulations, as multibodies of primitive (or mesh) shapes.

Friction follows PyBullet's rules: it multiplies the two bodies' coefficients, so the pads
carry 1.0 and an object its own value; spinning friction is multiplied too, so the pads
carry the soft-finger torsion length and a dynamic object its friction coefficient (the pair
gives the torque mu * F_n * length).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from adapters.panda_model import tactile_panda_urdf
from adapters.pybullet.engine import pb
from harness.kernel import scene as sc

FINGER_JOINTS = (9, 10)  # left, right


def pybullet_panda_urdf(detailed_visuals: bool) -> str:
    """From pybullet_data's Panda. Its visuals default to the convex collision meshes: the
    detailed visual meshes are 9 MB of OBJ that PyBullet re-parses at every episode's clean
    rebuild (60 ms against 10 ms), for images a policy sees at 128 px anyway."""
    import pybullet_data

    return tactile_panda_urdf(Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf",
                              "package://meshes/", "pybullet",
                              visual_from_collision=not detailed_visuals)


@dataclass
class Built:
    """Engine ids of a built scene, by scene name."""

    robot: int
    bodies: dict[str, int] = field(default_factory=dict)  # scene name -> body id
    links: dict[str, tuple[int, int]] = field(default_factory=dict)  # "art/link" -> (id, i)
    names: dict[tuple[int, int], str] = field(default_factory=dict)  # (id, link) -> name


def load_robot(client: int, urdf: str, pad_friction: float, torsion_length: float) -> int:
    robot = pb.loadURDF(urdf, basePosition=[0, 0, 0], useFixedBase=True,
                        flags=pb.URDF_ENABLE_CACHED_GRAPHICS_SHAPES, physicsClientId=client)
    for j in FINGER_JOINTS:  # free the fingers from PyBullet's default velocity motors
        pb.setJointMotorControl2(robot, j, pb.VELOCITY_CONTROL, force=0.0,
                                 physicsClientId=client)
        pb.changeDynamics(robot, j, lateralFriction=pad_friction,
                          spinningFriction=torsion_length, jointDamping=0.0,
                          physicsClientId=client)
    return robot


def _shape_args(shape: sc.Shape, visual: bool) -> dict:
    g = shape.geometry
    if isinstance(g, sc.Box):
        args = {"shapeType": pb.GEOM_BOX, "halfExtents": list(g.half_extents)}
    elif isinstance(g, (sc.Cylinder, sc.Capsule)):
        kind = pb.GEOM_CYLINDER if isinstance(g, sc.Cylinder) else pb.GEOM_CAPSULE
        args = {"shapeType": kind, "radius": g.radius,
                ("length" if visual else "height"): g.length}
    elif isinstance(g, sc.Sphere):
        args = {"shapeType": pb.GEOM_SPHERE, "radius": g.radius}
    elif isinstance(g, sc.Mesh):
        args = {"shapeType": pb.GEOM_MESH, "fileName": g.path, "meshScale": list(g.scale)}
    else:
        raise TypeError(f"unsupported geometry {g!r}")
    return args


def _shapes(client: int, shapes: tuple[sc.Shape, ...]) -> tuple[int, int]:
    """Collision and visual shape ids; several shapes become one compound."""
    if len(shapes) == 1:
        s = shapes[0]
        col = pb.createCollisionShape(**_shape_args(s, False),
                                      collisionFramePosition=s.local_pose.p.tolist(),
                                      collisionFrameOrientation=s.local_pose.q.tolist(),
                                      physicsClientId=client)
        vis = pb.createVisualShape(**_shape_args(s, True), rgbaColor=list(s.rgba),
                                   visualFramePosition=s.local_pose.p.tolist(),
                                   visualFrameOrientation=s.local_pose.q.tolist(),
                                   physicsClientId=client)
        return col, vis
    kinds = [_shape_args(s, False) for s in shapes]
    common = {
        "shapeTypes": [k["shapeType"] for k in kinds],
        "halfExtents": [k.get("halfExtents", [0, 0, 0]) for k in kinds],
        "radii": [k.get("radius", 0.0) for k in kinds],
        "lengths": [k.get("height", 0.0) for k in kinds],
        "fileNames": [k.get("fileName", "") for k in kinds],
        "meshScales": [k.get("meshScale", [1, 1, 1]) for k in kinds],
    }
    positions = [s.local_pose.p.tolist() for s in shapes]
    orientations = [s.local_pose.q.tolist() for s in shapes]
    col = pb.createCollisionShapeArray(**common, collisionFramePositions=positions,
                                       collisionFrameOrientations=orientations,
                                       physicsClientId=client)
    vis = pb.createVisualShapeArray(**common, visualFramePositions=positions,
                                    visualFrameOrientations=orientations,
                                    physicsClientId=client)
    return col, vis


def add_body(client: int, built: Built, body: sc.Body) -> None:
    col, vis = _shapes(client, body.shapes)
    bid = pb.createMultiBody(baseMass=body.mass, baseCollisionShapeIndex=col,
                             baseVisualShapeIndex=vis, basePosition=body.pose.p.tolist(),
                             baseOrientation=body.pose.q.tolist(), physicsClientId=client)
    # PyBullet multiplies the pair's spinning coefficients: mu here times the pad's
    # torsion length gives the soft-finger torque mu * F_n * length (static bodies: 0).
    pb.changeDynamics(bid, -1, lateralFriction=body.friction, restitution=body.restitution,
                      spinningFriction=0.0 if body.static else body.friction,
                      physicsClientId=client)
    if len(body.shapes) > 1:
        pb.changeVisualShape(bid, -1, rgbaColor=list(body.shapes[0].rgba),
                             physicsClientId=client)
    built.bodies[body.name] = bid
    built.names[(bid, -1)] = body.name


def add_articulation(client: int, built: Built, art: sc.Articulation) -> None:
    base_col, base_vis = _shapes(client, art.base_shapes)
    index = {"base": 0}
    masses, cols, viss, poss, orns, parents, types, axes = [], [], [], [], [], [], [], []
    for i, link in enumerate(art.links):
        col, vis = _shapes(client, link.shapes)
        masses.append(link.mass)
        cols.append(col)
        viss.append(vis)
        poss.append(link.joint_pose.p.tolist())
        orns.append(link.joint_pose.q.tolist())
        parents.append(index[link.parent])
        types.append(pb.JOINT_REVOLUTE if link.joint_type == "revolute" else pb.JOINT_PRISMATIC)
        axes.append(list(link.axis))
        index[link.name] = i + 1
    n = len(art.links)
    bid = pb.createMultiBody(
        baseMass=art.base_mass, baseCollisionShapeIndex=base_col, baseVisualShapeIndex=base_vis,
        basePosition=art.pose.p.tolist(), baseOrientation=art.pose.q.tolist(),
        linkMasses=masses, linkCollisionShapeIndices=cols, linkVisualShapeIndices=viss,
        linkPositions=poss, linkOrientations=orns,
        linkInertialFramePositions=[list(sc.centre_of_mass(link.shapes)) for link in art.links],
        linkInertialFrameOrientations=[[0, 0, 0, 1]] * n,
        linkParentIndices=parents, linkJointTypes=types, linkJointAxis=axes,
        physicsClientId=client)
    built.bodies[art.name] = bid
    built.names[(bid, -1)] = art.name
    pb.changeDynamics(bid, -1, lateralFriction=art.friction, physicsClientId=client)
    for i, link in enumerate(art.links):
        key = f"{art.name}/{link.name}"
        built.links[key] = (bid, i)
        built.names[(bid, i)] = key
        pb.changeDynamics(bid, i, lateralFriction=link.contact_friction,
                          spinningFriction=link.contact_friction,
                          jointDamping=link.damping, jointLowerLimit=link.limits[0],
                          jointUpperLimit=link.limits[1], physicsClientId=client)
        # Joint friction as a zero-velocity motor with a force cap (PyBullet's idiom).
        pb.setJointMotorControl2(bid, i, pb.VELOCITY_CONTROL, targetVelocity=0.0,
                                 force=link.friction, physicsClientId=client)
