"""Writing a new plugin distribution from templates (``vpcframe new-plugin NAME --kind KIND``)."""
