"""Reads VTU files with VTK's own XML reader and prints what it read as JSON, one object per
file on its own line: the test in vtu_readback.rs compares it with what krossa wrote.

Floats are given as the integer bit patterns of their IEEE doubles (exact, whatever the JSON
float parser). Usage: python read_vtu.py FILE.vtu [FILE.vtu ...]
"""

import json
import sys

import numpy as np
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkCommonCore import vtkIdList
from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader

VTK_POLYHEDRON = 42


def float_bits(a):
    return np.ascontiguousarray(a, dtype="<f8").reshape(-1).view("<u8").tolist()


def read(path):
    reader = vtkXMLUnstructuredGridReader()
    reader.SetFileName(path)
    reader.Update()
    if reader.GetErrorCode() != 0:
        raise SystemExit(f"{path}: VTK reader error code {reader.GetErrorCode()}")
    grid = reader.GetOutput()
    n_cells = grid.GetNumberOfCells()
    points = grid.GetPoints()
    out = {
        "points": float_bits(vtk_to_numpy(points.GetData())) if points is not None else [],
        "types": [],
        "cells": [],
        "faces": [],
        "cell_data": {},
    }
    ids = vtkIdList()
    for c in range(n_cells):
        t = grid.GetCellType(c)
        out["types"].append(t)
        grid.GetCellPoints(c, ids)
        out["cells"].append([ids.GetId(k) for k in range(ids.GetNumberOfIds())])
        faces = []
        if t == VTK_POLYHEDRON:
            # Face stream: n_faces, then n_points and the point ids of each face.
            grid.GetFaceStream(c, ids)
            stream = [ids.GetId(k) for k in range(ids.GetNumberOfIds())]
            k = 1
            for _ in range(stream[0]):
                n = stream[k]
                faces.append(stream[k + 1 : k + 1 + n])
                k += 1 + n
        out["faces"].append(faces)
    cd = grid.GetCellData()
    for a in range(cd.GetNumberOfArrays()):
        arr = cd.GetArray(a)
        values = vtk_to_numpy(arr)
        if values.dtype.kind == "f":
            data = {"float_bits": float_bits(values)}
        else:
            data = {"ints": values.reshape(-1).astype(np.int64).tolist()}
        data["components"] = arr.GetNumberOfComponents()
        data["vtk_type"] = arr.GetDataTypeAsString()
        out["cell_data"][arr.GetName()] = data
    return out


if __name__ == "__main__":
    for path in sys.argv[1:]:
        print(json.dumps(read(path)))
