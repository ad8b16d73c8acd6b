#!/usr/bin/python3
"""Reads the ParaView snapshots of cofsweep cases back with VTK's own reader and checks
them against the archive (h5py) and the cell's STL files (cofsweep export-mesh).

  check_snapshots.py ARCHIVE STL_DIR INTERMEDIATE CASE_ID...

INTERMEDIATE: the number of snapshots expected during the shear (--snapshot-every-mm).
Independent of cofsweep's code: the PVD is read as XML, every VTU with
vtkXMLUnstructuredGridReader (Debian's python3-vtk9), the archive with h5py.
Exit code 0 when every check holds; the failures are printed.
"""
import math
import os
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import vtk
from vtk.util.numpy_support import vtk_to_numpy

failures = []
# The chaotic quantities the checks bound, their worst values over the files read
# (printed, so that their scatter can be measured: docs/validation.md).
margins = {}


def worst(name, value, larger_is_worse=True):
    old = margins.get(name)
    if old is None or (value > old if larger_is_worse else value < old):
        margins[name] = value


def check(condition, message):
    if not condition:
        failures.append(message)
    return condition


def read_vtu(path):
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(path)
    reader.Update()
    grid = reader.GetOutput()
    if reader.GetErrorCode() != 0 or grid is None:
        raise RuntimeError(path + ": VTK cannot read it")
    return grid


def point_array(grid, name):
    a = grid.GetPointData().GetArray(name)
    if a is None:
        raise RuntimeError("no point array " + name)
    return vtk_to_numpy(a).astype(np.float64)


def stl_triangles(path):
    """The triangles of an ASCII STL file, as an (n, 3, 3) array."""
    vertices = []
    with open(path) as f:
        for line in f:
            words = line.split()
            if words and words[0] == "vertex":
                vertices.append([float(w) for w in words[1:4]])
    return np.array(vertices).reshape(-1, 3, 3)


def close(a, b, what, rel=2e-7, atol=0.0):
    """Equal to float precision: the VTU holds Float32, the archive float64."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if not check(a.shape == b.shape, f"{what}: shape {a.shape} != {b.shape}"):
        return
    scale = max(float(np.max(np.abs(b))) if b.size else 0.0, 1e-300)
    err = float(np.max(np.abs(a - b))) if a.size else 0.0
    check(err <= rel * scale + atol, f"{what}: differs by {err:g} (scale {scale:g})")


def check_case(archive, stl_dir, intermediate, case_id):
    folder = os.path.splitext(archive)[0] + ".snapshots"
    pvd = os.path.join(folder, case_id + ".pvd")
    if not check(os.path.isfile(pvd), f"{pvd} is missing"):
        return
    root = ET.parse(pvd).getroot()
    check(root.get("type") == "Collection", "the PVD is not a Collection")
    entries = root.findall("./Collection/DataSet")
    check(len(entries) % 2 == 0 and len(entries) > 0, f"{len(entries)} DataSet entries: not pairs")
    steps = []
    for k in range(0, len(entries) - 1, 2):
        p, m = entries[k], entries[k + 1]
        check(p.get("part") == "0" and m.get("part") == "1", "part 0 particles, part 1 meshes")
        check(p.get("timestep") == m.get("timestep"), "the two parts of a time step have one time")
        steps.append((float(p.get("timestep")), p.get("phase"), os.path.join(folder, p.get("file")),
                      os.path.join(folder, m.get("file"))))
    times = [s[0] for s in steps]
    check(all(b > a for a, b in zip(times, times[1:])), f"time steps not increasing: {times}")
    phases = [s[1] for s in steps]
    during = [ph for ph in phases if ph.startswith("shear at ")]
    with h5py.File(archive, "r") as h5:
        stages = sorted(h5["case"][case_id]["failure"].keys()) if "failure" in h5["case"][case_id] else []
    # The shear-to-failure stages end with one snapshot, the last stage's end.
    last = "failure" if stages else "shear"
    expected = ["settle", "consolidation"] + during + ["shear"] + (["failure"] if stages else [])
    check(phases == expected, f"phases {phases}, expected {expected}")
    check(len(during) == intermediate, f"{len(during)} snapshots during the shear, expected {intermediate}")

    with h5py.File(archive, "r") as h5:
        case = h5["case"][case_id]
        d_p = float(case.attrs["particles.diameter_m"])
        spread = float(case.attrs["particles.diameter_spread"])
        rho = float(case.attrs["particles.density_kg_m3"])
        g = float(case.attrs["numerics.gravity_m_s2"])
        r_cell = 0.5 * float(case.attrs["cell.diameter_m"])
        top = float(case.attrs["cell.top_ring_top_m"])
        counts = {"settle": int(case["settle/particle_count"][-1]),
                  "consolidation": int(case["consolidation/particle_count"][-1]),
                  "shear": int(case["particle_count"][-1])}
        lid = {"settle": float(case["settle/lid_position_m"][-1]),
               "consolidation": float(case["consolidation/lid_position_m"][-1]),
               "shear": float(case["lid_position_m"][-1])}
        displacement = float(case["displacement_m"][-1])
        ring = {"shear": displacement}
        if stages:
            stage = case["failure"][stages[-1]]
            counts["failure"] = int(stage["particle_count"][-1])
            lid["failure"] = float(stage["lid_position_m"][-1])
            ring["failure"] = float(stage["displacement_m"][-1])
        fp = case["final_packing"]
        final = {name: np.array(fp[name]) for name in ("id", "position_m", "radius_m", "velocity_m_s",
                                                        "angular_velocity_rad_s")}
        final_time = float(fp.attrs["time_s"])
    check(final["position_m"].shape == (counts[last], 3), "final_packing/position_m is n x 3")

    stl = {name: stl_triangles(os.path.join(stl_dir, name + ".stl")) for name in ("bottom", "top", "lid")}
    r_lo, r_hi = 0.5 * d_p * (1 - spread), 0.5 * d_p * (1 + spread)
    mesh_points = {}
    for time_s, phase, particles_file, meshes_file in steps:
        where = f"{case_id} {phase}"
        grid = read_vtu(particles_file)
        n = grid.GetNumberOfPoints()
        if phase in counts:
            check(n == counts[phase], f"{where}: {n} particles, the archive's particle_count says {counts[phase]}")
        else:
            check(counts["shear"] <= n <= counts["consolidation"], f"{where}: {n} particles")
        check(grid.GetNumberOfCells() == n, f"{where}: one vertex cell per particle")
        tv = grid.GetFieldData().GetArray("TimeValue")
        check(tv is not None and abs(tv.GetValue(0) - time_s) <= 1e-12 * max(1.0, time_s),
              f"{where}: TimeValue is the collection's time")
        x = vtk_to_numpy(grid.GetPoints().GetData()).astype(np.float64)
        radius = point_array(grid, "radius_m")
        check(bool(np.all((radius >= r_lo * (1 - 1e-6)) & (radius <= r_hi * (1 + 1e-6)))),
              f"{where}: radii outside [{r_lo:g}, {r_hi:g}]: {radius.min():g} .. {radius.max():g}")
        if spread > 0:
            check(radius.max() - radius.min() > 0.5 * (r_hi - r_lo), f"{where}: radii do not spread over their range")
        # Inside the cell: within the ring's radius of its axis, or (below the shear plane)
        # of the bottom ring's displaced axis; above the floor, below the lid.
        ring_x = ring.get(phase, 0.0)
        if phase.startswith("shear at "):
            ring_x = 1e-3 * float(phase.split()[2])
            check(0 < ring_x < displacement, f"{where}: not within the shear")
        radial = np.minimum(np.hypot(x[:, 0], x[:, 1]), np.hypot(x[:, 0] - ring_x, x[:, 1]))
        worst("beyond the ring (d_p)", float(np.max(radial + radius - r_cell)) / d_p)
        worst("below the floor (d_p)", float(np.max(radius - x[:, 2])) / d_p)
        if phase in lid:
            worst("above the lid (d_p)", float(np.max(x[:, 2] + radius - lid[phase])) / d_p)
        # The bound, 0.15 d_p, is an overlap with the wall, not an escape (that is a whole
        # d_p or more). Measured on 16 cases (small case, seeds 1-8, both contact-loop code
        # paths), the largest over each case's files: beyond the ring 0.006-0.014 d_p,
        # below the floor 0.026-0.042, above the lid 0.030-0.045 (sd 0.005): the bound
        # lies 20 sd beyond the mean. (0.05 d_p, the bound before, was 3 sd from it.)
        reach = 0.15 * d_p
        check(bool(np.all(radial + radius <= r_cell + reach)), f"{where}: a particle outside the ring")
        check(bool(np.all(x[:, 2] - radius >= -reach)) and bool(np.all(x[:, 2] + radius <= top)),
              f"{where}: a particle below the floor or above the top ring")
        if phase in lid:
            check(bool(np.all(x[:, 2] + radius <= lid[phase] + reach)), f"{where}: a particle above the lid")
        force = point_array(grid, "contact_force_n")
        check(bool(np.all(np.isfinite(force)) and np.all(force >= 0)), f"{where}: contact forces not finite")
        if phase == "settle":
            # The settled bed at rest: each particle's contacts carry about its weight.
            # Measured on the 16 cases above: the median 0.99-1.13 (mean 1.03, sd 0.03);
            # the bounds (0.75, 1.4; 0.8 and 1.25 before) lie 9 and 12 sd from the mean, and
            # the largest seen is 2.4 times nearer the mean than the upper bound.
            weight = rho * 4.0 / 3.0 * math.pi * radius ** 3 * g
            ratio = float(np.median(force / weight))
            worst("settled median force / weight, high", ratio)
            worst("settled median force / weight, low", ratio, larger_is_worse=False)
            check(0.75 < ratio < 1.4, f"{where}: median contact force / weight = {ratio:g}, not about 1")
        if phase == "consolidation":
            weight = rho * 4.0 / 3.0 * math.pi * radius ** 3 * g
            # Measured on the 16 cases above: 13.7-43.4 at 2 kPa.
            worst("consolidated median force / weight", float(np.median(force / weight)), larger_is_worse=False)
            check(float(np.median(force / weight)) > 2, f"{where}: the consolidated bed carries no more than its weight")
        if phase == last:
            check(abs(time_s - final_time) <= 1e-12 * final_time, f"{where}: time is final_packing's time_s")
            ids = point_array(grid, "id")
            check(np.array_equal(ids, final["id"].astype(np.float64)), f"{where}: ids are final_packing's")
            close(x, final["position_m"], f"{where}: positions vs final_packing", atol=1e-12)
            close(radius, final["radius_m"], f"{where}: radii vs final_packing")
            close(point_array(grid, "velocity_m_s"), final["velocity_m_s"], f"{where}: velocities vs final_packing",
                  atol=1e-12)
            close(point_array(grid, "angular_velocity_rad_s"), final["angular_velocity_rad_s"],
                  f"{where}: angular velocities vs final_packing", atol=1e-9)

        meshes = read_vtu(meshes_file)
        mesh_id = vtk_to_numpy(meshes.GetCellData().GetArray("mesh"))
        for k, name in enumerate(("bottom", "top", "lid")):
            check(int(np.sum(mesh_id == k)) == len(stl[name]),
                  f"{where}: mesh {k} has {int(np.sum(mesh_id == k))} triangles, {name}.stl {len(stl[name])}")
            check(all(meshes.GetCellType(c) == vtk.VTK_TRIANGLE for c in range(meshes.GetNumberOfCells())),
                  f"{where}: cells are triangles")
        points = vtk_to_numpy(meshes.GetPoints().GetData()).astype(np.float64)
        per_mesh = {}
        for k, name in enumerate(("bottom", "top", "lid")):
            used = set()
            for c in np.nonzero(mesh_id == k)[0]:
                ids = meshes.GetCell(int(c)).GetPointIds()
                used.update(ids.GetId(j) for j in range(3))
            per_mesh[name] = points[sorted(used)]
        mesh_points[phase] = per_mesh

    # The meshes where they were: at the settle's end as export-mesh builds the cell (the
    # lid parked at its start height); at the shear's end the bottom ring moved by the
    # archive's displacement and the lid by the change of its archived position.
    settle = mesh_points.get("settle")
    sheared = mesh_points.get(last)
    if settle is None or sheared is None:
        check(False, f"{case_id}: no settle or shear snapshot")
        return
    for name in ("bottom", "top", "lid"):
        corners = stl[name].reshape(-1, 3)
        nearest = np.array([np.min(np.linalg.norm(corners - p, axis=1)) for p in settle[name]])
        check(float(nearest.max()) <= 1e-6 * r_cell, f"{case_id} settle: {name} mesh is not {name}.stl")
    close(sheared["bottom"], settle["bottom"] + [ring[last], 0.0, 0.0], f"{case_id}: bottom ring moved by the shear",
          atol=1e-9)
    close(sheared["top"], settle["top"], f"{case_id}: the top ring stands", atol=1e-9)
    close(sheared["lid"], settle["lid"] + [0.0, 0.0, lid[last] - lid["settle"]],
          f"{case_id}: the lid moved by its archived position", atol=1e-9)


def main():
    if len(sys.argv) < 5:
        print(__doc__)
        return 2
    archive, stl_dir, intermediate = sys.argv[1], sys.argv[2], int(sys.argv[3])
    for case_id in sys.argv[4:]:
        try:
            check_case(archive, stl_dir, intermediate, case_id)
        except Exception as e:  # a file VTK or h5py cannot read is a failure too
            failures.append(f"{case_id}: {type(e).__name__}: {e}")
    for f in failures:
        print("FAIL:", f)
    print("margins: " + ", ".join(f"{k} {v:.4g}" for k, v in sorted(margins.items())))
    print(f"{len(sys.argv) - 4} case(s) checked, {len(failures)} failure(s)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
