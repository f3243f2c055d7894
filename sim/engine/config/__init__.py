"""Configuration of runs: parameters and scenario files."""

import lazy_loader as _lazy

# Each name is imported from its module when first used (the names and their modules
# are in __init__.pyi), so that a command loads only what it runs.
__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
