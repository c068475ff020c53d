"""Contact models and their cones: grasp-matrix blocks and friction cones (models), the
margin ζ_i (margin), the scaled SOCP layout (conic), linearized cones for cross-checks
(linearized)."""
