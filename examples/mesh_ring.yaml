# The ring of torus.yaml as a triangle mesh (ring.stl, written by make_mesh.py), held by
# the same three fingers. Contacts are snapped to the mesh and slide on it; `normals:
# smooth` interpolates vertex normals, as suits a mesh that approximates a smooth ring.
#
#   python examples/make_mesh.py        # (re)writes examples/ring.stl
#   conegrasp check examples/mesh_ring.yaml --rho 2
#   conegrasp show examples/mesh_ring.yaml --rho 2 --out ring.png
name: mesh-ring
object:
  mesh: ring.stl
  units: mm
  normals: smooth
contacts:
  - {type: PCwF, position: [30, 0, 8], mu: 0.5}
  - {type: PCwF, position: [30, 0, -8], mu: 0.5}
  - {type: PCwF, position: [-38, 0, 0], mu: 0.5}
