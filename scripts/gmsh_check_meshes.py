#!/usr/bin/env python3
"""Meshes written by Gmsh itself (the `gmsh` PyPI package, used in development only; not a
pinned test peer: its wheel is large) to check vpg's MSH 4.1 reader on real Gmsh output:
entities, physical groups, quadratic boundary faces and Gmsh's tet10 numbering.

    pip install gmsh==4.15.2
    python3 scripts/gmsh_check_meshes.py OUTDIR
    vpg model mesh OUTDIR/cantilever_tet10.msh --fix ROOT --modes 3 --json
    vpg model mesh OUTDIR/plate_quad4.msh --thickness-mm 10 --modes 8 --json

cantilever_tet10.msh: the 0.6 m x 20 mm x 30 mm steel cantilever of tests/tests/mesh_cli.rs,
unstructured 10-node tetrahedra of at most 10 mm, the root face as physical group ROOT (Euler-
Bernoulli: 46.418 Hz weak axis, 69.626 Hz strong axis). plate_quad4.msh: the free 1 m square
plate recombined into quadrangles of at most 50 mm (Leissa: lambda_1 = 13.468, 33.53 Hz at
10 mm steel).
"""

import os
import sys

import gmsh

out = sys.argv[1] if len(sys.argv) > 1 else "."
os.makedirs(out, exist_ok=True)
gmsh.initialize()
gmsh.option.setNumber("General.Terminal", 0)
gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)

gmsh.model.add("cantilever")
box = gmsh.model.occ.addBox(0, 0, 0, 0.6, 0.02, 0.03)
gmsh.model.occ.synchronize()
faces = gmsh.model.getBoundary([(3, box)], oriented=False)
root = [f[1] for f in faces if abs(gmsh.model.occ.getCenterOfMass(2, f[1])[0]) < 1e-9]
gmsh.model.addPhysicalGroup(3, [box], name="body")
gmsh.model.addPhysicalGroup(2, root, name="ROOT")
gmsh.option.setNumber("Mesh.MeshSizeMax", 0.01)
gmsh.option.setNumber("Mesh.ElementOrder", 2)
gmsh.model.mesh.generate(3)
gmsh.write(os.path.join(out, "cantilever_tet10.msh"))
gmsh.clear()

gmsh.model.add("plate")
s = gmsh.model.occ.addRectangle(0, 0, 0, 1, 1)
gmsh.model.occ.synchronize()
gmsh.model.addPhysicalGroup(2, [s], name="plate")
gmsh.option.setNumber("Mesh.ElementOrder", 1)
gmsh.option.setNumber("Mesh.RecombineAll", 1)
gmsh.option.setNumber("Mesh.MeshSizeMax", 0.05)
gmsh.model.mesh.generate(2)
gmsh.write(os.path.join(out, "plate_quad4.msh"))
gmsh.finalize()
