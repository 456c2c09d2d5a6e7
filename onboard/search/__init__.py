"""Policy search onboard: the greedy search (`greedy`) and the recompute after a failure
(`recompute`). `DEFAULT_BUDGET` lives here, light, for the command-line parser."""

DEFAULT_BUDGET = 2.0  # s, the recompute's time budget (see `recompute`)
