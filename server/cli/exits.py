"""Exit statuses of ``kdmr`` and the error that carries one.

=====  ==============================================================================
code   meaning
=====  ==============================================================================
0      done; every check passed (``kdmr study``: a feasible answer)
1      a check failed: ``--check``, or by default a diverged arm, a tip-over or a motor
       voltage over the supply (``kdmr study``: no member met the constraints)
2      bad input: an unknown option, an unreadable or invalid scenario, ``--set`` or
       ``--check``, an ``-o`` suffix that is not one of the formats
3      could not be done: the store is unusable, the server is unreachable, refused the
       token or failed, a run is not stored
=====  ==============================================================================
"""

from __future__ import annotations

OK, CHECK_FAILED, BAD_INPUT, UNAVAILABLE = 0, 1, 2, 3


class CliError(Exception):
    """A command stops: ``message`` goes to stderr and ``code`` is the exit status."""

    def __init__(self, message: str, code: int = BAD_INPUT) -> None:
        super().__init__(message)
        self.code = code
