"""SIGINT/SIGTERM that arrived before a spin loop took over: one record for armctl and nodes.

Before a verb's or a node's spin loop installs its stop flag (``node_main.stop_on_signals``),
a signal raises KeyboardInterrupt. Raised inside an import-lock callback or a finalizer,
Python swallows it ("Exception ignored in ..."), and the stop would be lost: the process would
go on running. So the early handlers of ``arm_tools.cli`` and ``arm_tools.node_main`` also
append the signal here, and ``stop_on_signals`` starts with its flag set when the list is not
empty. Import-light on purpose: both modules import it before anything heavy.
"""

from __future__ import annotations

received: list[int] = []
