"""Training the networks: data batches, per-network tasks, the resumable (distributed) loop."""
