"""Wheel build hook: compile the control path with mypyc, or leave it pure Python and say why.

The modules listed as `modules` under `[tool.hatch.build.targets.wheel.hooks.custom]` in
pyproject.toml (the gateway's and the emulator's per-cycle code) are compiled to C extension
modules from the very same sources. The wheel then carries both: Python imports an extension
before the source beside it. Nothing is reimplemented and nothing behaves differently (the tests
hold the installed build to the source's traces, bit for bit); a cycle takes about half the CPU.

Without a C compiler or Python's headers, or with LASHGATE_PURE=1 in the environment, the wheel
is pure Python and the build prints why. An editable install (`pip install -e .`) is never
compiled: an extension built from a file would keep running after the file is edited.

Either way the wheel carries `gateway/_build.json`: which modules are compiled, or why none is
(gateway.build_info reads it; `lashgate --version` prints it).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from importlib.util import module_from_spec, spec_from_file_location
from pathlib import Path

from hatchling.builders.hooks.plugin.interface import BuildHookInterface

_TYPE_ERROR = re.compile(r"\.py:\d+: error:")

# run in a fresh interpreter: setuptools' and mypyc's state stays out of the build backend
_COMPILE = r"""
import os, sys
from setuptools import setup
from mypyc.build import mypycify
out, modules = sys.argv[1], sys.argv[2:]
extensions = mypycify(["--follow-imports=silent", "--ignore-missing-imports",
                       "--cache-dir", os.path.join(out, "mypy-cache")] + modules,
                      opt_level="3", group_name="lashgate_core", target_dir=os.path.join(out, "c"))
setup(name="lashgate-core", packages=[], py_modules=[], ext_modules=extensions,
      script_args=["build_ext", "--build-lib", os.path.join(out, "lib"),
                   "--build-temp", os.path.join(out, "obj"), "-j", str(os.cpu_count() or 1)])
"""


class CompileHook(BuildHookInterface):
    PLUGIN_NAME = "custom"

    def initialize(self, version: str, build_data: dict) -> None:
        if self.target_name != "wheel":
            return
        if version == "editable":  # no note either: gateway.build_info says a checkout runs its sources
            return
        modules = self.config.get("modules", [])
        self._work = tempfile.mkdtemp(prefix="lashgate-build-")
        compiler = (os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc").split()[0]
        if os.environ.get("LASHGATE_PURE"):
            info = _pure("asked", "built with LASHGATE_PURE set")
        elif shutil.which(compiler) is None:
            info = self._pure("toolchain", f"no C compiler ({compiler!r} is not on PATH)")
        elif not os.path.isfile(os.path.join(sysconfig.get_paths()["include"], "Python.h")):
            info = self._pure("toolchain", "no Python headers (Python.h; on Debian: apt install python3-dev)")
        else:
            info = self._compile(modules, build_data)
        info["source_digest"] = _build_info(self.root).source_digest(Path(self.root))
        marker = os.path.join(self._work, "_build.json")
        with open(marker, "w") as f:
            json.dump(info, f, indent=1)
        build_data["force_include"][marker] = "gateway/_build.json"

    def _compile(self, modules: list[str], build_data: dict) -> dict:
        self.app.display_info(f"lashgate: compiling {len(modules)} modules of the control path with mypyc "
                              "(LASHGATE_PURE=1 skips this)")
        try:
            done = subprocess.run([sys.executable, "-c", _COMPILE, self._work, *modules], cwd=self.root,
                                  capture_output=True, text=True, timeout=1800)
        except (OSError, subprocess.TimeoutExpired) as exc:
            return self._pure("failed", f"mypyc did not run: {exc}")
        if done.returncode != 0:
            lines = (done.stdout + done.stderr).strip().splitlines()
            typing = [line for line in lines if _TYPE_ERROR.search(line)]
            if typing:  # the sources are not mypyc-clean: a developer's to mend
                return self._pure("failed", "mypyc refused the sources:\n" + "\n".join(typing[:20]))
            return self._pure("toolchain", f"the C build failed (exit {done.returncode}); its last lines:\n"
                              + "\n".join(lines[-12:]))
        lib = os.path.join(self._work, "lib")
        suffix = sysconfig.get_config_var("EXT_SUFFIX")
        built = {}  # the extension's path in the wheel: where it was built
        for folder, _, files in os.walk(lib):
            for name in files:
                if name.endswith(suffix):
                    path = os.path.join(folder, name)
                    built[os.path.relpath(path, lib).replace(os.sep, "/")] = path
        compiled = sorted(m.removesuffix(".py").replace("/", ".") for m in modules
                          if m.removesuffix(".py") + suffix in built)
        if len(compiled) != len(modules):
            return self._pure("failed", f"mypyc built {len(compiled)} of the {len(modules)} modules")
        for inside, path in built.items():
            build_data["force_include"][path] = inside
        build_data["pure_python"] = False
        build_data["infer_tag"] = True
        return {"compiled": compiled, "pure": None, "why_not": None}

    def _pure(self, kind: str, why: str) -> dict:
        self.app.display_warning(f"lashgate: the control path stays pure Python (a cycle costs about twice the "
                                 f"CPU): {why}")
        return _pure(kind, why)

    def finalize(self, version: str, build_data: dict, artifact_path: str) -> None:
        if getattr(self, "_work", None):
            shutil.rmtree(self._work, ignore_errors=True)


def _pure(kind: str, why: str) -> dict:
    """kind: asked (LASHGATE_PURE), toolchain (no C compiler or Python headers, or the C
    build broke), failed (mypyc refused the sources: the tests fail on it)."""
    return {"compiled": [], "pure": kind, "why_not": why.splitlines()[0], "detail": why}


def _build_info(root: str):
    """gateway/build_info.py, loaded by its path (importing the package would need its dependencies)."""
    spec = spec_from_file_location("lashgate_build_info", os.path.join(root, "gateway", "build_info.py"))
    module = module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
