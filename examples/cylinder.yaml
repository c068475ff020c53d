# A cylinder of radius 15 (axis z, 0 <= z <= 60) grasped by three point contacts with
# friction, 120 degrees apart at mid height. Each slides on the cylinder.
#
#   conegrasp check examples/cylinder.yaml --rho 3
#   conegrasp show examples/cylinder.yaml --rho 3 --out cylinder.png
name: cylinder
contacts:
  - type: PCwF
    position: [15, 0, 30]
    mu: 0.5
    surface: {type: cylinder, center: [0, 0, 0], axis: [0, 0, 1], radius: 15, length_range: [0, 60]}
  - type: PCwF
    position: [-7.5, 12.990381056766580, 30]
    mu: 0.5
    surface: {type: cylinder, center: [0, 0, 0], axis: [0, 0, 1], radius: 15, length_range: [0, 60]}
  - type: PCwF
    position: [-7.5, -12.990381056766580, 36]
    mu: 0.5
    surface: {type: cylinder, center: [0, 0, 0], axis: [0, 0, 1], radius: 15, length_range: [0, 60]}
