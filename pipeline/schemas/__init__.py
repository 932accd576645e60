"""Package data: `config.schema.yaml`, every config key with its type, default and description
(read through `importlib.resources` by `pipeline.core.config`, so an installed package finds it as a checkout does)."""
