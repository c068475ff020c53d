"""Write the mesh of ``mesh_ring.yaml``: a ring (torus) of 32 x 16 facets as a binary STL.

Run from anywhere; the file lands next to this script unless ``--out`` names another path::

    python examples/make_mesh.py
    conegrasp check examples/mesh_ring.yaml --rho 2

The mesh comes from :func:`conegrasp.data.test_objects.ring_mesh` (a thin wrapper of
``trimesh.creation.torus``), so it is closed and outward-oriented as
:class:`conegrasp.surfaces.mesh.MeshSurface` requires.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from conegrasp.data.test_objects import ring_mesh


def main(argv=None) -> Path:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(Path(__file__).with_name("ring.stl")),
                    help="output mesh file (default: ring.stl next to this script)")
    args = ap.parse_args(argv)
    mesh = ring_mesh(major=30.0, minor=8.0, major_sections=32, minor_sections=16)
    out = Path(args.out)
    mesh.export(out)
    print(f"wrote {out} ({len(mesh.faces)} triangles)")
    return out


if __name__ == "__main__":
    main()
