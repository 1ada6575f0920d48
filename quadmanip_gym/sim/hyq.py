"""HyQ as example-robot-data ships it: its URDF (kinematics and inertias, read by pinocchio) and its visual
meshes. The meshes are .dae, which MuJoCo does not load: they are converted to .stl once (trimesh's collada
reader), cached, and drawn as visual-only geoms (no contact, no mass; the primitives they cover move to a
hidden geom group).
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from controllers.state import matrix_to_quat_wxyz

_MESH_RGBA = {"trunk": (0.55, 0.56, 0.6, 1.0), "hipassembly": (0.7, 0.35, 0.2, 1.0),
              "upperleg": (0.3, 0.3, 0.34, 1.0), "lowerleg": (0.7, 0.7, 0.74, 1.0)}
_DEFAULT_RGBA = (0.25, 0.25, 0.3, 1.0)
_HIDDEN_GROUP = 3  # MuJoCo's viewer and renderer draw geom groups 0-2 by default


def hyq_urdf() -> Path:
    """The HyQ URDF shipped by example-robot-data."""
    import example_robot_data as erd
    from example_robot_data.robots_loader import HyQLoader

    return Path(erd.getModelPath(HyQLoader.path)).resolve() / HyQLoader.path / "robots" / HyQLoader.urdf_filename


def hyq_urdf_model() -> pin.Model:
    """HyQ's kinematics and inertias as pinocchio parses its URDF (no geometry)."""
    return pin.buildModelFromUrdf(str(hyq_urdf()), pin.JointModelFreeFlyer())


def mesh_cache() -> Path:
    """Where converted meshes are kept ($XDG_CACHE_HOME or ~/.cache, then quadmanip_gym/meshes)."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "quadmanip_gym" / "meshes"


def hyq_visual_meshes(model: pin.Model) -> list[tuple[int, Path, pin.SE3]]:
    """(joint index, .stl path, placement in the joint's frame) of each HyQ visual mesh; converts a
    .dae to .stl on first use (trimesh + pycollada), then reads the cache."""
    import trimesh

    urdf = hyq_urdf()
    # The URDF names meshes package://example-robot-data/...; pinocchio wants the folder that holds
    # example-robot-data/ (urdf = <that>/example-robot-data/robots/hyq_description/robots/hyq*.urdf).
    visuals = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.VISUAL, package_dirs=[str(urdf.parents[4])])
    out, cache = [], mesh_cache()
    for obj in visuals.geometryObjects:
        source = Path(obj.meshPath)
        if source.suffix.lower() != ".dae":
            continue  # the URDF's primitive visuals (a foot sphere, an IMU box): ours are drawn already
        if not np.allclose(obj.meshScale, 1.0):
            raise ValueError(f"{source.name}: mesh scale {obj.meshScale} is not handled (expected 1 1 1)")
        target = cache / f"hyq_{source.stem}.stl"
        if not target.exists():
            cache.mkdir(parents=True, exist_ok=True)
            mesh = trimesh.load(source, force="mesh")
            tmp = target.with_suffix(f".{os.getpid()}.tmp")  # written whole, then renamed: safe for parallel builds
            mesh.export(tmp, file_type="stl")
            tmp.replace(target)
        out.append((obj.parentJoint, target, obj.placement))
    return out


def add_visual_meshes(spec, bodies: dict, model: pin.Model) -> None:
    """HyQ's meshes as visual-only geoms on their bodies (`bodies`: pinocchio joint index -> MjSpec body); the
    primitives they replace are hidden."""
    for body in bodies.values():
        for geom in body.geoms:
            if geom.type in (mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CAPSULE):
                geom.group = _HIDDEN_GROUP  # still collides; just not drawn
    for joint, path, placement in hyq_visual_meshes(model):
        name = path.stem
        if spec.mesh(name) is None:
            spec.add_mesh(name=name, file=str(path))
        bodies[joint].add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name, pos=list(placement.translation),
                               quat=matrix_to_quat_wxyz(placement.rotation), contype=0, conaffinity=0, group=1,
                               rgba=list(_MESH_RGBA.get(name.removeprefix("hyq_"), _DEFAULT_RGBA)))
