"""Solver backends that know nothing of grasps: Clarabel's cones and sparse matrices
(clarabel_). The SCIP model of (40) is posed over the regions of an uncertain grasp and lives
beside the global method that uses it (:mod:`conegrasp.problem1.scip_model`)."""
