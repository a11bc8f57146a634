"""``arm_controller.base`` (the interface's home before issue 18) still imports, with a
DeprecationWarning, and hands out the very objects of interface / registry / errors, so user
controllers written against it (examples/my_controller) keep working for one release."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest
from arm_controller import errors, interface, registry


def test_base_warns_and_re_exports_the_same_objects() -> None:
    sys.modules.pop("arm_controller.base", None)
    with pytest.warns(DeprecationWarning, match="arm_controller.base is deprecated"):
        base = importlib.import_module("arm_controller.base")
    assert base.Controller is interface.Controller
    assert base.BatchLaw is interface.BatchLaw and base.LoopBatchLaw is interface.LoopBatchLaw
    assert base.ControllerStatus is interface.ControllerStatus
    assert base.Transition is interface.Transition
    assert base.ControllerError is errors.ControllerError
    assert base.make_controller is registry.make_controller
    assert base.controller_names is registry.controller_names
    assert base.register_controller is registry.register_controller


def test_a_controller_subclassing_the_old_base_runs() -> None:
    """A subclass of ``arm_controller.base.Controller`` (as examples/my_controller is) is a
    controller of the registry: the registry's own subclass check accepts it."""
    code = (
        "import warnings, numpy as np\n"
        "warnings.simplefilter('ignore', DeprecationWarning)\n"
        "from arm_controller.base import Controller, ControllerStatus, register_controller\n"
        "from arm_controller.registry import make_controller\n"
        "from arm_model import ArmModel\n"
        "@register_controller('old_style')\n"
        "class Zero(Controller):\n"
        "    def compute(self, t, q, dq):\n"
        "        return self.saturate(np.ones(2) * 50.0)\n"
        "    def status(self):\n"
        "        return ControllerStatus(self.name, 'posture')\n"
        "ctrl = make_controller('old_style', ArmModel.from_preset('lai2011_table1'), None,"
        " [30.0, 40.0])\n"
        "print(ctrl.compute(0.0, np.zeros(3), np.zeros(3)).tolist())\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    assert out.stdout.strip() == "[30.0, 40.0]"
