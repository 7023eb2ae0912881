"""``python -m ancf_opt.cli``: the same as the ``ancf-opt`` command."""
from .commands import console

console()
