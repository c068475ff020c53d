"""Reports: the paper's reproduction (reproduce, paper_report), figures (plots), 3D views
(view), benchmarks (bench) and the one numpy-to-JSON conversion (jsonable)."""
