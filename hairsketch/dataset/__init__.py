"""Training data: procedural (or USC-HairSalon) hairstyles rendered into network samples."""
