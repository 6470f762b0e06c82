"""The workbench's 3-D view (viser): a problem's scene from its domain's ``Drawing``, a LAZY
run's events drawn live as they arrive, and a solved plan played back.  Viser is imported only
by the modules that draw, never by the planner, the database or a headless server."""
