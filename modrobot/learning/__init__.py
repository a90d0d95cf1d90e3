"""Learning on assemblies: reach tasks, task sets and the MLSH trainer (needs the
``learning`` extra: torch and gymnasium)."""
