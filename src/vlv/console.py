"""What a run prints: vlv's own messages and progress bars on the console, third-party chatter in the log.

Lightning, W&B, torch and the other libraries a run uses print tips, device banners and deprecation
warnings (about 110 lines a tiny run). `quiet_console()` keeps them out of the console and in the run's log
file (Hydra's `<run>/train.log`): the console handlers of the root logger pass only records of vlv's and
Hydra's loggers, errors of any logger, and Python warnings raised from vlv's own code; the file handlers
keep everything. Python warnings go through logging (`logging.captureWarnings`), so they reach the file.
A leaf of the import layers (it imports nothing of vlv).
"""

from __future__ import annotations

import logging
import os
import sys

# loggers whose INFO records a user reads on the console
CONSOLE_LOGGERS = ("vlv", "__main__", "hydra", "HYDRA")
# libraries that attach their own console handler (and so print each record twice under Hydra's)
OWN_HANDLERS = ("lightning", "lightning.pytorch", "lightning.fabric", "pytorch_lightning")


class ConsoleFilter(logging.Filter):
    """Passes vlv's and Hydra's records, anything at ERROR or above, and warnings raised in vlv's code."""

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno >= logging.ERROR:
            return True
        name = record.name
        if name == "py.warnings":  # "<file>:<line>: <Category>: <message>"
            where = record.getMessage().split(":", 1)[0]
            return f"{os.sep}vlv{os.sep}" in where
        return any(name == n or name.startswith(n + ".") for n in CONSOLE_LOGGERS)


def _is_console(handler: logging.Handler) -> bool:
    return (isinstance(handler, logging.StreamHandler) and not isinstance(handler, logging.FileHandler)
            and getattr(handler, "stream", None) in (sys.stderr, sys.stdout, sys.__stderr__, sys.__stdout__))


def quiet_console() -> None:
    """Filter the root logger's console handlers (idempotent); see the module docstring."""
    logging.captureWarnings(True)
    os.environ.setdefault("WANDB_SILENT", "true")
    for h in logging.getLogger().handlers:
        if _is_console(h) and not any(isinstance(f, ConsoleFilter) for f in h.filters):
            h.addFilter(ConsoleFilter())
    import lightning  # noqa: F401  # its import attaches the console handlers removed here

    for name in OWN_HANDLERS:  # their records go to the root's handlers once, filtered there
        lib = logging.getLogger(name)
        for h in list(lib.handlers):
            if _is_console(h):
                lib.removeHandler(h)
        lib.propagate = True
