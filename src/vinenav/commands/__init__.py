"""Sub-commands of the ``vinenav`` CLI, one module per stage.

Each module defines ``register(app)`` that adds its commands to the typer app; ``vinenav.cli``
calls it. Command modules import their pipeline lazily, inside the command function, so that
``vinenav --help`` and light commands never pay for OpenCV, PyBullet or matplotlib.
"""
