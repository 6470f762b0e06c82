"""The workbench's live 3D view: a viser server, in the same process as the REST API, that
draws a problem's scene from its domain's ``Drawing`` (the robot, tables, blocks, goal) and,
fed a run's events, what LAZY does on it (skeleton candidates, sampled values, failed
refinements); a problem's tab poses it by dragging its objects (``posing``).  The view is a tool for watching the algorithm; it is not part of the paper's
method.  Nothing here is imported by the planner, the store or a ``--headless`` server: viser is
imported inside the functions that need it.
"""
