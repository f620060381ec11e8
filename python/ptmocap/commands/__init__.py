"""Sub-commands of ``ptmocap``; each module defines ``register(subparsers)``."""
