"""The only modules that talk to a solver: Clarabel (clarabel_) and SCIP (scip_)."""
