#!/usr/bin/env python3
"""Independent readers of a run's result.xdmf + result.h5: h5py, meshio and the XML itself.

Usage: check_result_files.py OUT_DIR

OUT_DIR is what `grainfrac-worker run` wrote for a scene with `output.hdf5: true`. Checks the
SPEC layout, the `units` attribute of every dataset, the plane-strain stress tensor, and that
meshio's TimeSeriesReader reads the XDMF with the cell data ParaView users colour by. Exits 1
with the first failed check; prints one line per reader on success.
"""

import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import meshio
import numpy as np

TENSOR = "xx xy xz yx yy yz zx zy zz"


def fail(msg):
    print(f"FAILED: {msg}", file=sys.stderr)
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)


def text(v):
    return v.decode() if isinstance(v, bytes) else str(v)


def check_h5(out, summary):
    n, e, c = summary["nodes"], summary["triangles"], summary["cohesive_elements"]
    with h5py.File(out / "result.h5", "r") as f:
        check(int(f.attrs["grainfrac_layout"]) == 1, "grainfrac_layout is 1")
        scene = json.loads(text(f.attrs["scene"]))
        datasets = []
        f.visititems(lambda name, o: datasets.append(name) if isinstance(o, h5py.Dataset) else None)
        for name in datasets:
            check("units" in f[name].attrs, f"/{name} has a units attribute")
        want_units = {
            "mesh/nodes": "m",
            "mesh/triangle_grain": "1",
            "cracks/time_s": "s",
            "cracks/x": "m",
            "curve/time_s": "s",
            "curve/axial_stress_mpa": "MPa",
            "curve/axial_strain": "1",
            "curve/platen_force_n": "N",
            "curve/kinetic_j": "J",
        }
        for name, unit in want_units.items():
            got = text(f[name].attrs["units"])
            check(got == unit, f"/{name} units: {got!r}, want {unit!r}")
        check(f["mesh/nodes"].shape == (n, 2), f"nodes {f['mesh/nodes'].shape} vs n = {n}")
        check(f["mesh/triangles"].shape == (e, 3), "triangles e×3")
        check(f["mesh/triangle_grain"].shape == (e,), "triangle_grain e")
        check(f["mesh/triangle_phase"].shape == (e,), "triangle_phase e")
        check(f["cohesive/kind"].shape == (c,), "cohesive/kind c")
        grains = f["mesh/triangle_grain"][()]
        check(grains.max() < summary["grains"], "grain ids below the grain count")
        phase = f["mesh/triangle_phase"][()]
        check(phase.max() < len(scene["phases"]), "phases index scene.phases")
        check(set(np.unique(f["cohesive/kind"][()])) <= {0, 1, 2}, "kinds are 0, 1, 2")
        nu = np.array([p["poisson_ratio"] for p in scene["phases"]])[phase]

        steps = sorted(f["snapshots"].keys())
        check(len(steps) >= 2, f"at least two snapshots, got {steps}")
        worst = 0.0
        for k in steps:
            g = f["snapshots"][k]
            check(g["displacement"].shape == (n, 2), f"{k}/displacement n×2")
            check(text(g["displacement"].attrs["units"]) == "m", f"{k}/displacement in m")
            s3, s9 = g["stress"][()], g["stress_tensor"][()]
            check(s3.shape == (e, 3) and s9.shape == (e, 9), f"{k}: stress e×3, stress_tensor e×9")
            s9 = s9.reshape(e, 3, 3)
            for d in ("stress", "stress_tensor"):
                check(text(g[d].attrs["units"]) == "Pa", f"{k}/{d} in Pa")
            check(text(g["stress_tensor"].attrs["components"]) == TENSOR, "tensor components")
            check(np.array_equal(s9, s9.transpose(0, 2, 1)), f"{k}: the tensor is symmetric")
            in_plane = np.stack([s9[:, 0, 0], s9[:, 1, 1], s9[:, 0, 1]], axis=1)
            check(np.array_equal(in_plane, s3), f"{k}: tensor xx yy xy = stress")
            check(not s9[:, 2, :2].any(), f"{k}: σxz = σyz = 0 in plane strain")
            # Plane strain: σzz = ν(σxx + σyy) to first order in the strain.
            scale = max(np.abs(s3).max(), 1.0)
            szz = s9[:, 2, 2]
            worst = max(worst, np.abs(szz - nu * (s3[:, 0] + s3[:, 1])).max() / scale)
            check(g["damage"].shape == (c,) and g["broken_mode"].shape == (c,), f"{k}: c joints")
        check(worst < 0.02, f"σzz departs from ν(σxx+σyy) by {worst:.3g} of the largest stress")
        last = f["snapshots"][steps[-1]]["stress_tensor"][()]
        check(np.abs(last).max() > 1e5, "the last step is loaded (|σ| > 0.1 MPa)")
        times = [float(f["snapshots"][k].attrs["time_s"]) for k in steps]
    print(
        f"h5py: {len(datasets)} datasets all with units; n={n} e={e} c={c}; "
        f"{len(steps)} snapshots; max |σzz - ν(σxx+σyy)| = {worst:.2e} of max |σ|"
    )
    return times


def check_xml(out, summary, times):
    e, c = summary["triangles"], summary["cohesive_elements"]
    root = ET.parse(out / "result.xdmf").getroot()
    domain = root.find("Domain")
    tops = [g for g in domain if g.tag == "Grid"]
    names = [g.get("Name") for g in tops]
    check(names == ["cohesive", "triangles"], f"top grids {names}")
    with h5py.File(out / "result.h5", "r") as f:
        for top in tops:
            check(top.get("CollectionType") == "Temporal", f"{top.get('Name')} is temporal")
            steps = list(top)
            check(len(steps) == len(times), f"{top.get('Name')}: one grid per snapshot")
            for step, t in zip(steps, times):
                check(step.get("Name") == top.get("Name"), "the same block name at every step")
                check(step.get("GridType") == "Uniform", "steps are uniform grids")
                check(float(step.find("Time").get("Value")) == t, "step time = time_s")
                units = {
                    i.get("Name"): i.get("Value") for i in step.findall("Information")
                }
                for a in step.findall("Attribute"):
                    check(f"units:{a.get('Name')}" in units, f"units of {a.get('Name')}")
                    item = a.find("DataItem")
                    file, path = item.text.split(":")
                    check(file == "result.h5", "data in result.h5")
                    dims = tuple(int(d) for d in item.get("Dimensions").split())
                    check(f[path].shape == dims, f"{path}: {f[path].shape} vs XDMF {dims}")
        tri = tops[1][-1]
        attrs = {a.get("Name"): a for a in tri.findall("Attribute")}
        check(set(attrs) == {"displacement", "stress", "grain", "phase"}, f"{set(attrs)}")
        check(attrs["stress"].get("AttributeType") == "Tensor", "stress is a full Tensor")
        check(attrs["stress"].get("Center") == "Cell", "stress per cell")
        coh = {a.get("Name") for a in tops[0][-1].findall("Attribute")}
        check(coh == {"boundary_kind", "damage", "broken_mode"}, f"{coh}")
        check(tops[0][-1].find("Topology").get("NumberOfElements") == str(c), "c quads")
        check(tri.find("Topology").get("NumberOfElements") == str(e), "e triangles")
    print(f"xml: blocks {names}, the same names at all {len(times)} steps, data paths resolve")


def check_meshio(out, summary, times):
    n, e = summary["nodes"], summary["triangles"]
    with meshio.xdmf.TimeSeriesReader(out / "result.xdmf") as reader:
        points, cells = reader.read_points_cells()
        check(points.shape == (n, 2), f"meshio points {points.shape}")
        check([b.type for b in cells] == ["triangle"], f"meshio cells {[b.type for b in cells]}")
        check(cells[0].data.shape == (e, 3), "meshio e triangles")
        check(reader.num_steps == len(times), "meshio steps")
        for k in range(reader.num_steps):
            t, point_data, cell_data = reader.read_data(k)
            check(t == times[k], f"meshio time of step {k}")
            check(point_data["displacement"].shape == (n, 2), "meshio displacement")
            stress = cell_data["stress"][0]
            check(stress.shape == (e, 9), f"meshio stress {stress.shape}")
            for name in ("grain", "phase"):
                check(cell_data[name][0].shape == (e,), f"meshio {name}")
    print(
        f"meshio {meshio.__version__}: {reader.num_steps} steps of {e} triangles, "
        f"cell data {sorted(cell_data)}, stress {stress.shape}, last σyy range "
        f"[{stress[:, 4].min() / 1e6:.1f}, {stress[:, 4].max() / 1e6:.1f}] MPa"
    )


def main():
    if len(sys.argv) != 2:
        fail(__doc__)
    out = Path(sys.argv[1])
    summary = json.loads((out / "summary.json").read_text())
    times = check_h5(out, summary)
    check_xml(out, summary, times)
    check_meshio(out, summary, times)
    print("all checks passed")


if __name__ == "__main__":
    main()
