"""MLSH in torch: networks, policies, PPO, the trainer and its configuration, checkpoints."""
