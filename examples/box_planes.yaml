# A 40 x 40 x 40 box held by two soft fingers pinching its x faces and a third finger
# from below. Each contact slides in the plane of its face; `polygon` gives the face's
# outline, so the face edges bound rho^U and `conegrasp show` draws the box.
#
#   conegrasp check examples/box_planes.yaml --rho 2
#   conegrasp tolerance examples/box_planes.yaml --root secant
name: box-planes
contacts:
  - type: SFCe
    position: [-20, 0, 4]
    normal: [1, 0, 0]
    mu: 0.4
    mu_s: 1.0
    surface:
      type: plane
      polygon: [[-20, -20, -20], [-20, 20, -20], [-20, 20, 20], [-20, -20, 20]]
  - type: SFCe
    position: [20, 0, 4]
    normal: [-1, 0, 0]
    mu: 0.4
    mu_s: 1.0
    surface:
      type: plane
      polygon: [[20, -20, -20], [20, -20, 20], [20, 20, 20], [20, 20, -20]]
  - type: PCwF
    position: [0, 5, -20]
    normal: [0, 0, 1]
    mu: 0.4
    surface:
      type: plane
      polygon: [[-20, -20, -20], [20, -20, -20], [20, 20, -20], [-20, 20, -20]]
