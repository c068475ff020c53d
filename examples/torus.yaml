# A ring (torus: major radius 30, tube radius 8, axis z) held by three fingers on the
# outside of its tube: two pinching it from above and below, one pushing inward.
#
#   conegrasp check examples/torus.yaml --rho 2
name: torus
contacts:
  - type: PCwF
    position: [30, 0, 8]
    mu: 0.5
    surface: {type: torus, center: [0, 0, 0], axis: [0, 0, 1], major_radius: 30, minor_radius: 8}
  - type: PCwF
    position: [30, 0, -8]
    mu: 0.5
    surface: {type: torus, center: [0, 0, 0], axis: [0, 0, 1], major_radius: 30, minor_radius: 8}
  - type: PCwF
    position: [-38, 0, 0]
    mu: 0.5
    surface: {type: torus, center: [0, 0, 0], axis: [0, 0, 1], major_radius: 30, minor_radius: 8}
