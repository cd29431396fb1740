"""Body-shape time series for ParaView: a ``.pvd`` collection of ``.vtp`` polylines.

Each sample of a trajectory becomes one polyline through the nodes (global
positions) with point data: curvature ``Omega`` (and its signed in-plane part
``curvature``), ``moment``, ``tension``, ``velocity``, ``friction`` (ground force),
``torque``, ``strain`` and ``radius`` (for ParaView's Tube filter, "vary radius
by scalar"). The ``.pvd`` index lists every file with its time. A scene with a terrain or a
friction map also gets ``ground.vts`` (:mod:`fem_rod.viz.environment`), one with obstacles
``obstacles.vtp`` (:mod:`fem_rod.viz.obstacles`). Written with
pyvista; the index is ParaView's small XML collection format.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from fem_rod.observables.gait import bending_curvature
from fem_rod.scene.model import Scene
from fem_rod.trajectory import Trajectory

POINT_DATA = {"Omega": "Omega", "M": "moment", "T": "tension", "V": "velocity", "F": "friction", "Q": "torque",
              "eps": "strain"}


def write_pvd(directory: str | Path, trajectory: Trajectory, scene: Scene, every: int = 1,
              stem: str = "body") -> Path:
    """Write ``<stem>.pvd`` and ``<stem>_<k>.vtp`` into ``directory``; returns the ``.pvd`` path."""
    import pyvista as pv

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    n = trajectory.s.size
    lines = np.concatenate([[n], np.arange(n)])
    curvature = bending_curvature(trajectory)
    collection = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    datasets = ET.SubElement(collection, "Collection")
    for k, index in enumerate(range(0, trajectory.t.size, every)):
        body = pv.PolyData(np.ascontiguousarray(trajectory["r"][index]), lines=lines)
        for name, label in POINT_DATA.items():
            body.point_data[label] = np.ascontiguousarray(trajectory[name][index])
        body.point_data["curvature"] = curvature[index]
        body.point_data["s"] = trajectory.s
        body.point_data["radius"] = np.full(n, scene.body.radius)
        file_name = f"{stem}_{k:05d}.vtp"
        body.save(directory / file_name)
        ET.SubElement(datasets, "DataSet", timestep=repr(float(trajectory.t[index])), part="0", file=file_name)
    index_path = directory / f"{stem}.pvd"
    ET.ElementTree(collection).write(index_path, xml_declaration=True)
    from fem_rod.viz.environment import varies, write_ground

    if varies(scene):   # the terrain / friction map under the body (ground.vts, docs/environment.md)
        write_ground(directory, scene, trajectory)

    from fem_rod.viz.obstacles import write_obstacles

    write_obstacles(directory, scene, trajectory)     # obstacles.vtp beside it, if the scene has obstacles
    return index_path


def read_pvd(path: str | Path) -> list[tuple[float, object]]:
    """(time, pyvista mesh) for every entry of a ``.pvd`` index."""
    import pyvista as pv

    path = Path(path)
    entries = ET.parse(path).getroot().find("Collection")
    return [(float(item.get("timestep")), pv.read(path.parent / item.get("file"))) for item in entries]
