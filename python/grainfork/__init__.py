"""grainfork: sheared, dry, frictional granular media in 2D, exactly reproducible.

A thin layer over grainfork's C++ libraries (docs/python.md): snapshots as numpy arrays,
simulations stepped bitwise as the CLI steps them, branch tests and run directories.
Errors are grainfork.Error (a ValueError) for bad input and grainfork.BlowUp (a
RuntimeError) for a numerical blow-up, with the CLI's messages.
"""

from ._core import (  # noqa: F401
    BlowUp,
    BranchOutput,
    Error,
    Run,
    Simulation,
    Snapshot,
    __version__,
    branch,
    git_commit,
    run_branch,
)
