"""The experiment pipeline: stages cached on disk by a hash of the config they depend on."""
