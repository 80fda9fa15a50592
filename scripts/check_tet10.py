#!/usr/bin/env python3
"""Independent frequencies of a 10-node tetrahedral mesh written as Abaqus .inp by vpg.

meshio (not our code) reads the input; scikit-fem (not our code) assembles linear
elasticity with quadratic (P2) vector elements on the tetrahedra's corner nodes (the same
space as straight-edged 10-node tets) and the consistent mass, clamps every node of the
node set given (all its DOFs; without --fix the part is free and its six rigid-body modes
come first), and SciPy's ARPACK solves K x = w^2 M x by shift-invert about 0 (about a
small negative shift for a free part, whose K is singular). Prints one JSON object: {"frequencies_hz": [...], "nodes": ..., "dofs": ...}.
Exit 0 on success, 1 on a bad input, 3 when a package is missing (the caller skips).

    python3 scripts/check_tet10.py beam.inp --fix ROOT --modes 8 --E 210e9 --nu 0.3 --rho 7850
    python3 scripts/check_tet10.py vehicles/meshes/lca_forged.inp --modes 12 --E 210e9 --nu 0.3 --rho 7850
"""

import argparse
import json
import sys

try:
    import meshio
    import numpy as np
    from scipy.sparse.linalg import eigsh
    import skfem
    from skfem import Basis, BilinearForm, ElementTetP2, ElementVectorH1, MeshTet, condense
    from skfem.helpers import dot
    from skfem.models.elasticity import lame_parameters, linear_elasticity
except ImportError as e:
    print(f"check_tet10: {e}; pip install -r tests/python-peers.txt", file=sys.stderr)
    sys.exit(3)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("inp")
    ap.add_argument("--fix", help="node set name (*NSET) to clamp (default: free)")
    ap.add_argument("--modes", type=int, default=8)
    ap.add_argument("--E", type=float, required=True)
    ap.add_argument("--nu", type=float, required=True)
    ap.add_argument("--rho", type=float, required=True)
    a = ap.parse_args()

    m = meshio.read(a.inp, file_format="abaqus")
    tets = np.vstack([c.data for c in m.cells if c.type == "tetra10"])
    if len(tets) == 0:
        print("check_tet10: no C3D10 elements", file=sys.stderr)
        sys.exit(1)
    sets = {k.upper(): v for k, v in m.point_sets.items()}
    if a.fix is not None and a.fix.upper() not in sets:
        print(f"check_tet10: no node set {a.fix} (have {sorted(sets)})", file=sys.stderr)
        sys.exit(1)

    # Corner nodes only, renumbered: scikit-fem makes its own edge DOFs for P2.
    corners = np.unique(tets[:, :4])
    renum = -np.ones(len(m.points), dtype=np.int64)
    renum[corners] = np.arange(len(corners))
    mesh = MeshTet(m.points[corners].T.copy(), renum[tets[:, :4]].T.copy())
    basis = Basis(mesh, ElementVectorH1(ElementTetP2()), intorder=4)

    K = linear_elasticity(*lame_parameters(a.E, a.nu)).assemble(basis)

    @BilinearForm
    def mass(u, v, w):
        return a.rho * dot(u, v)

    M = mass.assemble(basis)

    if a.fix is None:
        # Free: K is singular (six rigid-body modes); shift below zero, at -(2 pi 1 Hz)^2.
        w2, _ = eigsh(K, k=a.modes, M=M, sigma=-(2 * np.pi) ** 2, which="LM")
        f = np.sqrt(np.maximum(np.sort(w2), 0.0)) / (2 * np.pi)
        # Mass: the rigid translation along x through M.
        ux = basis.project(lambda x: np.stack([np.ones_like(x[0]), 0 * x[0], 0 * x[0]]))
        print(
            json.dumps(
                {
                    "frequencies_hz": [float(x) for x in f],
                    "nodes": int(len(m.points)),
                    "dofs": int(basis.N),
                    "fixed_dofs": 0,
                    "mass_kg": float(ux @ (M @ ux)),
                    "scikit_fem": skfem.__version__,
                }
            )
        )
        return
    clamp_points = m.points[sets[a.fix.upper()]]
    # Clamp every DOF whose location (vertex or edge midpoint) is a node of the set.
    tol = 1e-9 * np.ptp(m.points, axis=0).max()
    locs = basis.doflocs  # (3, ndofs)
    clamp = set(map(tuple, np.round(clamp_points / tol).astype(np.int64)))
    keys = np.round(locs.T / tol).astype(np.int64)
    fixed = np.array([i for i, k in enumerate(map(tuple, keys)) if k in clamp])
    if len(fixed) == 0:
        print("check_tet10: the node set clamps nothing", file=sys.stderr)
        sys.exit(1)
    Kc, Mc, _, _ = condense(K, M, D=fixed)
    w2, _ = eigsh(Kc, k=a.modes, M=Mc, sigma=0.0, which="LM")
    f = np.sqrt(np.maximum(np.sort(w2), 0.0)) / (2 * np.pi)
    print(
        json.dumps(
            {
                "frequencies_hz": [float(x) for x in f],
                "nodes": int(len(m.points)),
                "dofs": int(basis.N),
                "fixed_dofs": int(len(fixed)),
                "scikit_fem": skfem.__version__,
            }
        )
    )


if __name__ == "__main__":
    main()
