#!/usr/bin/env python3
"""Forged lower control arm of the default car (vehicles/c_segment_sedan.toml), left side.

Why: the default car's LCA must look like a real part, so that the demo's hot spots sit where
a real arm's are (at the fillets where the arms run into the eyes and the ball-joint boss),
not on the corners of a voxel mesh. This script builds the geometry with Gmsh's OpenCASCADE
kernel at the car's hard points, meshes it with 10-node tetrahedra and writes the Abaqus
input `lca_forged.inp` that vpg embeds (development only: `pip install gmsh==4.15.2`; the
product reads the committed .inp and never needs Gmsh).

Geometry (vehicle frame, m; ISO 8855, left side), built in the plane of the three hard
points: the planform (two bushing eyes and the ball-joint boss as disks, two arms of
ARM_WIDTH_M as strips) is extruded to ARM_HEIGHT_M, the eyes and the boss stand taller
(their *_LEN_M) with their bores along the plane normal, and every concave corner where an
arm runs into an eye or the boss is rounded with FILLET_M, as a forging's is. The arms' own
edges stay sharp (a real forging rounds them by 2-3 mm; OpenCASCADE's fillet of those edges
against the cylinders fails here, and the hot spots are at the junction fillets anyway).

Node sets written: FRONT_EYE, REAR_EYE, BALL_JOINT (the nodes on each bore: the RBE2 spiders
of the vehicle TOML tie them to the hard points) and SURFACE (every node on the outside but
the bores': the fatigue surface).

Run: python3 vehicles/meshes/lca_forged.py [--size M] [-o vehicles/meshes/lca_forged.inp]
"""
import argparse
import math
import sys

import gmsh
import numpy as np

# Hard points of vehicles/c_segment_sedan.toml, [front]: lca_front_m, lca_rear_m, ball_joint_m.
FRONT = np.array([0.10, 0.370, 0.200])
REAR = np.array([-0.26, 0.400, 0.215])
BALL = np.array([0.0, 0.720, 0.160])

# Section and eye dimensions (m).
ARM_WIDTH_M = 0.032      # in the plane of the arm
ARM_HEIGHT_M = 0.021     # along the plane normal
FRONT_EYE_R_M = 0.024    # outer radius of the front eye
FRONT_BORE_R_M = 0.015   # its bore (bushing outer sleeve)
FRONT_EYE_LEN_M = 0.036
REAR_EYE_R_M = 0.030     # rear eye
REAR_BORE_R_M = 0.019
REAR_EYE_LEN_M = 0.040
BOSS_R_M = 0.028         # ball-joint boss
BOSS_BORE_R_M = 0.012
BOSS_LEN_M = 0.040
FILLET_M = 0.010         # arm-to-eye and arm-to-boss fillets

STEEL = dict(youngs_pa=210e9, poisson=0.3, density_kgm3=7850.0)


def frame():
    e1 = REAR - FRONT
    e1 /= np.linalg.norm(e1)
    n = np.cross(REAR - FRONT, BALL - FRONT)
    n /= np.linalg.norm(n)
    if n[2] < 0:
        n = -n
    e2 = np.cross(n, e1)
    return e1, e2, n


def curves_of(vol):
    faces = gmsh.model.getBoundary([(3, vol)], combined=False, oriented=False)
    return sorted(set(c for _, c in gmsh.model.getBoundary(faces, combined=False, oriented=False)))


def run(size_m, fine_m, output):
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("lca_forged")
    occ = gmsh.model.occ
    e1, e2, n = frame()
    span = float(np.dot(REAR - FRONT, e1))
    b = BALL - FRONT
    bx, by = float(np.dot(b, e1)), float(np.dot(b, e2))
    # Local frame: x along e1 (front eye at the origin), y = e2, z = the plane normal.
    # The planform (eyes as disks, arms as strips) is fused in 2D and extruded to the arm
    # height; the eyes and the boss are taller cylinders on it.
    h = ARM_HEIGHT_M
    eyes = [(0.0, 0.0, FRONT_EYE_R_M, FRONT_EYE_LEN_M), (span, 0.0, REAR_EYE_R_M, REAR_EYE_LEN_M), (bx, by, BOSS_R_M, BOSS_LEN_M)]
    shapes = []
    for x, y, r, _ in eyes:
        shapes.append((2, occ.addDisk(x, y, -h / 2, r, r)))
    for ax, ay in [(0.0, 0.0), (span, 0.0)]:
        length = math.hypot(bx - ax, by - ay)
        t = occ.addRectangle(0, -ARM_WIDTH_M / 2, -h / 2, length, ARM_WIDTH_M)
        occ.rotate([(2, t)], 0, 0, 0, 0, 0, 1, math.atan2(by - ay, bx - ax))
        occ.translate([(2, t)], ax, ay, 0)
        shapes.append((2, t))
    plan, _ = occ.fuse(shapes[:1], shapes[1:])
    plate = occ.extrude(plan, 0, 0, h)
    plate = [d for d in plate if d[0] == 3]
    cyls = [(3, occ.addCylinder(x, y, -l / 2, 0, 0, l, r)) for x, y, r, l in eyes]
    fused, _ = occ.fuse(plate, cyls)
    occ.synchronize()
    vol = fused[0][1]
    # Fillet edges: the straight edges along z, through the arm height, where an arm's side
    # face meets an eye's or the boss's outline (the concave corners of the planform).
    junction = []
    for c in curves_of(vol):
        up, down = gmsh.model.getAdjacencies(1, c)
        faces = sorted(set(int(f) for f in up))
        if len(faces) != 2 or gmsh.model.getType(1, c) != "Line":
            continue
        x0, y0, z0, x1, y1, z1 = gmsh.model.getBoundingBox(1, c)
        if max(x1 - x0, y1 - y0) > 1e-6 or abs((z1 - z0) - h) > 1e-6:
            continue
        # (The extruded planform's curved faces are surfaces of extrusion, "Unknown" to
        # Gmsh; two plane faces would meet at a strip's own edge, which has none here.)
        if any(gmsh.model.getType(2, f) != "Plane" for f in faces):
            junction.append(c)
    if not junction:
        raise SystemExit("no arm-to-eye corner found to fillet")
    vol = occ.fillet([vol], junction, [FILLET_M], removeVolume=True)[0][1]
    occ.synchronize()
    print(f"{len(junction)} arm-to-eye corners filleted (R {FILLET_M} m)", file=sys.stderr)
    bores = [
        occ.addCylinder(0, 0, -FRONT_EYE_LEN_M, 0, 0, 2 * FRONT_EYE_LEN_M, FRONT_BORE_R_M),
        occ.addCylinder(span, 0, -REAR_EYE_LEN_M, 0, 0, 2 * REAR_EYE_LEN_M, REAR_BORE_R_M),
        occ.addCylinder(bx, by, -BOSS_LEN_M, 0, 0, 2 * BOSS_LEN_M, BOSS_BORE_R_M),
    ]
    cut, _ = occ.cut([(3, vol)], [(3, t) for t in bores])
    vol = cut[0][1]
    # To the vehicle frame: x_vehicle = FRONT + [e1 e2 n] x_local.
    r = np.column_stack([e1, e2, n])
    m = [r[0, 0], r[0, 1], r[0, 2], FRONT[0], r[1, 0], r[1, 1], r[1, 2], FRONT[1], r[2, 0], r[2, 1], r[2, 2], FRONT[2]]
    occ.affineTransform([(3, vol)], m)
    occ.synchronize()
    mass = occ.getMass(3, vol) * STEEL["density_kgm3"]
    print(f"volume {occ.getMass(3, vol)*1e6:.1f} cm3, mass {mass:.3f} kg", file=sys.stderr)
    groups = {}
    for name, p, rb, axis in [("FRONT_EYE", FRONT, FRONT_BORE_R_M, n), ("REAR_EYE", REAR, REAR_BORE_R_M, n), ("BALL_JOINT", BALL, BOSS_BORE_R_M, n)]:
        fs = []
        for d, f in gmsh.model.getBoundary([(3, vol)], combined=False, oriented=False):
            # Sample the face; a bore face lies at the bore radius from the axis everywhere.
            lo, hi = gmsh.model.getParametrizationBounds(2, f)
            uv = []
            for s in (0.25, 0.5, 0.75):
                for t in (0.25, 0.5, 0.75):
                    uv += [lo[0] + s * (hi[0] - lo[0]), lo[1] + t * (hi[1] - lo[1])]
            xyz = np.array(gmsh.model.getValue(2, f, uv)).reshape(-1, 3)
            rel = xyz - p
            radial = rel - np.outer(rel @ axis, axis)
            rad = np.linalg.norm(radial, axis=1)
            if np.all(np.abs(rad - rb) < 1e-6) and np.all(np.abs(rel @ axis) < 0.05):
                fs.append(f)
        if not fs:
            raise SystemExit(f"no bore faces found for {name}")
        groups[name] = fs
    gmsh.model.addPhysicalGroup(3, [vol], name="LCA")
    # Mesh: fine at the fillets and around the eyes, coarser along the arms.
    gmsh.option.setNumber("Mesh.MeshSizeMax", size_m)
    gmsh.option.setNumber("Mesh.MeshSizeMin", fine_m)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 8)
    gmsh.option.setNumber("Mesh.ElementOrder", 2)
    # Straight-sided 10-node tets (mid-edge nodes at the middle of the edges, not snapped to
    # the CAD): the element vpg integrates exactly, and the one scikit-fem's P2 reproduces
    # in scripts/check_tet10.py.
    gmsh.option.setNumber("Mesh.SecondOrderLinear", 1)
    gmsh.option.setNumber("Mesh.Algorithm3D", 1)
    gmsh.option.setNumber("Mesh.Optimize", 1)
    gmsh.model.mesh.generate(3)
    write_inp(output, vol, groups)
    gmsh.finalize()
    return 0


def write_inp(path, vol, groups):
    tags, coords, _ = gmsh.model.mesh.getNodes()
    coords = np.array(coords).reshape(-1, 3)
    etypes, etags, enodes = gmsh.model.mesh.getElements(3, vol)
    assert list(etypes) == [11], f"expected only 10-node tetrahedra, got types {etypes}"
    conn = np.array(enodes[0], dtype=np.int64).reshape(-1, 10)
    # Gmsh's 10-node tet numbers its last two mid-edge nodes (2-3, 1-3; 0-based corners)
    # the other way round from Abaqus C3D10 (1-4 then 2-4 ... i.e. 1-3 before 2-3).
    conn = conn[:, [0, 1, 2, 3, 4, 5, 6, 7, 9, 8]]
    used = np.unique(conn)
    index = {int(t): i for i, t in enumerate(tags)}
    renum = {int(t): k + 1 for k, t in enumerate(used)}
    # Surface nodes: nodes of the boundary faces' triangles.
    surf = set()
    for d, f in gmsh.model.getBoundary([(3, vol)], combined=False, oriented=False):
        nt, _, _ = gmsh.model.mesh.getNodes(2, f, includeBoundary=True)
        surf.update(int(t) for t in nt)
    sets = {}
    for name, fs in groups.items():
        s = set()
        for f in fs:
            nt, _, _ = gmsh.model.mesh.getNodes(2, f, includeBoundary=True)
            s.update(int(t) for t in nt)
        sets[name] = sorted(renum[t] for t in s)
    # The fatigue surface: the outside but the bores, where the RBE2 spiders (rigid
    # sleeves) make the stress an artefact of the connection.
    bore = set(v for name in groups for v in sets[name])
    sets["SURFACE"] = sorted(renum[t] for t in surf if t in renum and renum[t] not in bore)
    with open(path, "w") as out:
        out.write("** Forged lower control arm, left side, of vehicles/c_segment_sedan.toml (vpg default car).\n")
        out.write("** Written by vehicles/meshes/lca_forged.py (Gmsh %s, OpenCASCADE); SI units (m, kg, Pa).\n" % gmsh.__version__)
        out.write("** 10-node tetrahedra; node sets FRONT_EYE, REAR_EYE, BALL_JOINT (bores), SURFACE (outside but the bores).\n")
        out.write("*HEADING\nvpg default LCA (forged, tet10)\n*NODE\n")
        for t in used:
            x = coords[index[int(t)]]
            out.write(f"{renum[int(t)]}, {x[0]:.9g}, {x[1]:.9g}, {x[2]:.9g}\n")
        out.write("*ELEMENT, TYPE=C3D10, ELSET=LCA\n")
        for k, row in enumerate(conn):
            out.write(f"{k + 1}, " + ", ".join(str(renum[int(t)]) for t in row) + "\n")
        for name, ids in sets.items():
            out.write(f"*NSET, NSET={name}\n")
            for i in range(0, len(ids), 12):
                out.write(", ".join(str(v) for v in ids[i:i + 12]) + "\n")
        out.write("*SOLID SECTION, ELSET=LCA, MATERIAL=STEEL\n*MATERIAL, NAME=STEEL\n")
        out.write(f"*ELASTIC\n{STEEL['youngs_pa']:.6g}, {STEEL['poisson']}\n*DENSITY\n{STEEL['density_kgm3']}\n")
    print(f"{path}: {len(used)} nodes, {len(conn)} C3D10, sets " + ", ".join(f"{k} {len(v)}" for k, v in sets.items()), file=sys.stderr)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=float, default=0.016, help="largest element size (m)")
    ap.add_argument("--fine-size", type=float, default=0.007, help="smallest element size (m)")
    ap.add_argument("-o", "--output", default="vehicles/meshes/lca_forged.inp")
    a = ap.parse_args()
    sys.exit(run(a.size, a.fine_size, a.output))


if __name__ == "__main__":
    main()
