"""vinenav: localization of a vineyard ground robot, and proof of how well it is localized."""

import logging

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())
