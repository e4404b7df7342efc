"""Request and response models, one family per resource.  The parameter
models are generated from :data:`stz_core.registry.REGISTRY`."""
