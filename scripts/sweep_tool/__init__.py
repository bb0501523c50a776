"""chute-sim sweeps: the sweep file (spec), the checks before any run (prepare), one task (task), the runners (runners) and the summary (gather). The entry point is scripts/sweep."""
