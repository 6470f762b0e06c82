"""The packaged checkpoints of the learned skeleton-search policy (``default.pt`` is the one
``LazyConfig.model = "default"`` names; ``lazytamp.planner.policy.checkpoint.resolve_model``)."""
