"""Reports: the paper's reproduction (reproduce, paper_report), figures (plots), 3D views
(view) and benchmarks (bench). (The numpy-to-JSON conversion the results write themselves
through is :mod:`conegrasp.jsonable`.)"""
