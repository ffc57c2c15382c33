#!/usr/bin/env python3
"""Independent check of a gmsh MSH file written by `krossa mesh` (meshio).

Usage: python3 scripts/check_msh.py rock/rock.msh [ELEMENTS]

Reads the file with meshio (`pip install meshio`), checks that it holds tetrahedra in the
physical group "rock" (dimension 3) and triangles in the group "surface" (dimension 2),
that every tetrahedron is positively oriented, and (when ELEMENTS is given) that the
tetrahedron count is ELEMENTS. Prints a one-line summary; exits non-zero on a failure.
"""
import sys

import meshio
import numpy as np


def main() -> int:
    path = sys.argv[1]
    m = meshio.read(path)
    groups = {name: (int(v[0]), int(v[1])) for name, v in m.field_data.items()}
    assert groups.get("rock", (None, 3))[1] == 3, f"no volume group 'rock': {groups}"
    assert groups.get("surface", (None, 2))[1] == 2, f"no surface group 'surface': {groups}"
    rock_tag, surface_tag = groups["rock"][0], groups["surface"][0]
    physical = m.cell_data["gmsh:physical"]
    counts = {}
    for block, tags in zip(m.cells, physical):
        expected = {"tetra": rock_tag, "triangle": surface_tag}[block.type]
        assert np.all(tags == expected), f"{block.type} not all in group {expected}"
        counts[block.type] = counts.get(block.type, 0) + len(block.data)
    tets = np.concatenate([b.data for b in m.cells if b.type == "tetra"])
    p = m.points[tets]
    vol = np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0]) / 6
    assert np.all(vol > 0), f"{np.sum(vol <= 0)} tetrahedra not positively oriented"
    if len(sys.argv) > 2:
        assert counts["tetra"] == int(sys.argv[2]), f"{counts['tetra']} tetrahedra"
    print(
        f"{path}: meshio {meshio.__version__}: {len(m.points)} points, "
        f"{counts.get('tetra', 0)} tetra in 'rock' (tag {rock_tag}), "
        f"{counts.get('triangle', 0)} triangles in 'surface' (tag {surface_tag}), "
        f"volume {vol.sum():.6e} m3"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
