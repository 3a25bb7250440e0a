"""Tools that work on the user's hair and inputs."""
