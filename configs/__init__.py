"""The bundled training configs: a wheel ships this directory as the package `agents.configs`.

Read them with `agents.config.config_file(name)` or `agents.config.bundled_configs()`.
"""
