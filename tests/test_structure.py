"""Structure promises: the emulator stands apart from the gateway's cores, and the gateway's belief
about the mechanics is its own configuration section, not the emulator's plant."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

from gateway.config import AxisModelConfig, load_preset
from gateway.core import GatewayCore
from gateway.motion import MotionCue


def imported(modules: str, forbidden: str) -> str:
    """The modules matching the `forbidden` expression (of m) that importing `modules` loads."""
    code = f"import sys, {modules}; print(' '.join(sorted(m for m in sys.modules if {forbidden})))"
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()


def test_the_emulator_imports_no_gateway_core_or_controller():
    bad = imported("emulator.core, emulator.faults", "m.startswith(('gateway.control', 'gateway.core', "
                   "'gateway.axis', 'gateway.machine', 'gateway.runners', 'gateway.bench'))")
    assert bad == "", f"the emulator imports {bad}"


def test_the_gateway_believes_its_model_section_not_the_plant():
    cfg = load_preset("motion-base-3dof")
    front = cfg.axes["front"]
    assert front.model == AxisModelConfig.of_plant(front.plant), "absent, the model is the plant's"
    believed = dataclasses.replace(front.model, stiffness=front.plant.shaft.stiffness / 2, backlash=0.01)
    cfg2 = dataclasses.replace(cfg, axes={**cfg.axes, "front": dataclasses.replace(front, model=believed)})
    a = GatewayCore(cfg2, MotionCue(cfg2)).axes["front"]
    assert a.encoder_disagreement_limit == 0.01 + 0.5 * front.limits.max_torque / believed.stiffness
    b = GatewayCore(cfg, MotionCue(cfg)).axes["front"]
    assert b.encoder_disagreement_limit != a.encoder_disagreement_limit


def test_the_protocol_package_imports_nothing_else_of_the_project_and_no_dbc_parser():
    bad = imported("gateway.protocol, gateway.protocol.profiles, gateway.protocol.dbc, gateway.protocol.port",
                   "(m.startswith(('gateway.', 'emulator')) and not m.startswith('gateway.protocol')) "
                   "or m.startswith('cantools')")
    assert bad == "", f"gateway.protocol imports {bad}"


def test_the_cli_only_parses_and_formats_no_runner_and_no_import_cycle_between_its_modules():
    import ast
    from pathlib import Path

    cli = Path(__file__).resolve().parents[1] / "gateway" / "cli"
    imports: dict[str, set[str]] = {}
    for path in cli.glob("*.py"):
        tree = ast.parse(path.read_text())
        names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
        assert not names & {"RealTimeRunner", "PacedRunner", "LockStep"}, f"{path.name} builds a runner"
        imports[path.stem] = {node.module.rsplit(".", 1)[1] for node in ast.walk(tree)
                              if isinstance(node, ast.ImportFrom) and node.module
                              and node.module.startswith("gateway.cli.")}

    def reaches(start: str, goal: str, seen: set[str]) -> bool:
        return any(m == goal or (m not in seen and reaches(m, goal, seen | {m})) for m in imports.get(start, ()))

    cycles = [m for m in imports if reaches(m, m, set())]
    assert cycles == [], f"import cycle through {cycles}"


def test_a_session_on_a_bus_without_the_built_in_emulator_loads_neither_the_emulator_nor_numba():
    # on a real bus the daemon needs no physics: numba and the emulator's compiled kernel cost
    # a quarter to a third of the start-up CPU and some 60 MiB (over a second more in the UML guest) for nothing
    code = ("import sys\n"
            "from gateway.config import load_preset\n"
            "from gateway.core import GatewayCore\n"
            "from gateway.motion import MotionCue\n"
            "from gateway.runners.session import session_runner\n"
            "cfg = load_preset('motion-base-3dof')\n"
            "core = GatewayCore(cfg, MotionCue(cfg))\n"
            "with session_runner(cfg, core, with_emulator=False) as (runner, emulator):\n"
            "    runner.run(until=0.02)\n"
            "print(' '.join(sorted(m for m in sys.modules if m.startswith(('emulator', 'numba', 'llvmlite')))))\n")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert loaded == "", f"a session without the built-in emulator loads {loaded}"
