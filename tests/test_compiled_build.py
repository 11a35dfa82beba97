"""The compiled control path (a wheel's mypyc build, .build/compile_hook.py) is the source, bit for bit.

The suite imports the checkout's sources. Where the environment also has lashgate installed from a
wheel (the README's `pip install '.[test]'` does that), these tests run that installation in a
fresh interpreter that cannot see the checkout, and hold it to the sources: the same lock-step
traces on the presets whose controllers differ, and every module the build says it compiled
loads as compiled.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from gateway.build_info import built_from, describe, source_digest

CHECKOUT = Path(__file__).resolve().parents[1]

# (preset, simulated seconds): the torque inverse with a load encoder, the ODrive's without one,
# and the 6-axis machine's mix of controllers
RUNS = (("motion-base-3dof", 2.0), ("motion-base-3dof-odrive", 1.0), ("motion-base-6dof", 0.5))

_HASH = """
import hashlib
from gateway.bench.simulate import simulate
from gateway.config import load_preset
def traces_hash(runs):
    h = hashlib.sha256()
    for preset, seconds in runs:
        traces = simulate(load_preset(preset), seconds)
        for name in sorted(traces):
            for channel in sorted(traces[name].data):
                h.update(traces[name].data[channel].tobytes())
            h.update(repr(traces[name].contacts).encode())
    return h.hexdigest()
"""

# what the codec makes of every field of every built-in message given odd values (halves, which
# Python rounds to even; an int where a float is declared, a float where an int is, None, NaN, a
# value off the wire's range, a string, numpy's scalars), the others zero: the frame, or the
# error's kind and words, and what that frame decodes to
_CODEC = """
import dataclasses
import numpy
from gateway.protocol import Codec, NodeScaling
from gateway.protocol.codegen import built_in_protocols
# (not numpy.float32: the interpreter computes with it in single precision, compiled code in double,
# as the compiled controllers do with any float they are given)
ODD = (0, 1, 1.0, 2.5, 3.5, -0.5, -1, True, None, float("nan"), 1e30, "x", numpy.float64(2.5), numpy.int64(3))
def codec_answers():
    scaling = NodeScaling(motor_counts_per_rev=4096, gear_ratio=50, rated_torque=514, load_counts_per_rev=131072)
    answers = []
    for protocol in built_in_protocols():
        codec = Codec({1: scaling}, protocol)
        for spec in protocol.messages:
            fields = [f.name for f in dataclasses.fields(spec.cls)]
            for field in fields:
                for value in ODD:
                    kwargs = {f: (1 if f == "node" else 0) for f in fields}
                    kwargs[field] = value
                    try:
                        frame = codec.encode(spec.cls(**kwargs))
                        got = (frame.arbitration_id, bytes(frame.data).hex(), frame.dlc, repr(codec.decode(frame)))
                    except Exception as exc:
                        got = (type(exc).__name__, str(exc))
                    answers.append(repr((protocol.name, spec.name, field, repr(value), got)))
    return answers
"""

# the motion stream's rebuilt targets (the service's interpolators, which no lock-step run uses): a
# stream with jitter, a change of rate, stalls, lost samples, bursts, and values that are ints or
# numpy's floats; every (position, velocity, acceleration) they give, as floats
_STREAM = """
import math, random
import numpy
from gateway.motion.stream_interpolation import CubicStream, HeldTarget
def stream_answers():
    answers = []
    for margin in (0.0, 0.25, 1.0):
        for kind in ("b-spline", "hold"):
            rng = random.Random(7)
            s = CubicStream(margin) if kind == "b-spline" else HeldTarget(0.5)
            t = 0.0
            for n in range(400):
                t += (1 / 60 if n < 200 else 1 / 100) + rng.gauss(0.0, 0.001)
                if n % 53 == 7:
                    t += 0.08
                value = 0.05 * math.sin(0.07 * n) + 0.004 * rng.random()
                if n % 37 == 3:
                    value = int(value > 0)
                elif n % 41 == 4:
                    value = numpy.float64(value)
                s.add(value, t, 2 if n % 71 == 5 else 5 if n % 151 == 9 else 0)
                for _ in range(3 if n % 97 == 11 else 0):
                    s.add(value, t)
                for j in range(4):
                    answers.append(repr(tuple(float(v) for v in s.at(t + 0.0008 * j))))
            answers.append(repr((s.period, s.latency)))
    return answers
"""

_INSTALLED = _HASH + _CODEC + _STREAM + """
import json, sys
import gateway
from pathlib import Path
from gateway.build_info import build_info, built_from, describe
info = build_info()
out = {"location": gateway.__file__, "info": info, "describe": describe(info)}
out["built_from_checkout"] = built_from(info, Path(%r))
if "--hash" in sys.argv:
    out["hash"] = traces_hash(%r)
if "--codec" in sys.argv:
    out["codec"] = codec_answers()
if "--stream" in sys.argv:
    out["stream"] = stream_answers()
print(json.dumps(out))
""" % (str(CHECKOUT), RUNS)


def _installed(*args: str) -> dict:
    """The installed lashgate, in an isolated interpreter (-I: neither the checkout nor PYTHONPATH on
    its path), run from outside the checkout."""
    done = subprocess.run([sys.executable, "-I", "-c", _INSTALLED, *args], capture_output=True, text=True,
                          cwd="/", timeout=600)
    if done.returncode != 0 and "No module named 'gateway'" in done.stderr:
        pytest.skip("lashgate is not installed in this environment (only the checkout is on the path)")
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def _installed_build() -> dict:
    found = _installed()
    if Path(found["location"]).resolve() == (CHECKOUT / "gateway" / "__init__.py").resolve():
        pytest.skip("the installed lashgate is this checkout (an editable install): no build to compare")
    info = found["info"]
    assert info["pure"] != "failed", f"the wheel's mypyc build failed: {info.get('detail')}"
    if not info["compiled"]:
        pytest.skip(f"the installed lashgate is pure Python: {info['why_not']}")
    assert found["built_from_checkout"], ("the installed lashgate was built from other sources than this "
                                          "checkout's: install it again (pip install .)")
    return found


def _same_answers(what: str, code: str, at_least: int) -> None:
    """`code`'s {what}_answers(), run by the installed build and by the sources, are the same list."""
    _installed_build()
    installed = _installed(f"--{what}")[what]
    namespace: dict = {}
    exec(code, namespace)
    ours = namespace[f"{what}_answers"]()
    assert len(installed) == len(ours) > at_least
    differ = [(a, b) for a, b in zip(installed, ours) if a != b]
    assert not differ, f"{len(differ)} answers differ, e.g. compiled {differ[0][0]} against sources {differ[0][1]}"


def test_every_module_the_build_compiled_loads_compiled():
    found = _installed_build()
    info = found["info"]
    assert info["loaded"] == info["compiled"], found["describe"]
    assert "compiled with mypyc" in found["describe"]


def test_the_compiled_control_path_runs_exactly_as_its_sources():
    _installed_build()
    installed = _installed("--hash")["hash"]
    namespace: dict = {}
    exec(_HASH, namespace)
    assert installed == namespace["traces_hash"](RUNS)


def test_the_compiled_codec_takes_and_refuses_what_its_sources_do():
    """Odd values in every field of every built-in message: the compiled codec's frames, refusals
    (an EncodeError, never a TypeError the sources would not raise) and decodes are the sources'."""
    _same_answers("codec", _CODEC, at_least=500)


def test_the_compiled_motion_stream_rebuilds_the_targets_its_sources_do():
    """The service's interpolators, compiled, give the sources' targets on a stream with jitter,
    a change of rate, stalls, lost samples, bursts, ints and numpy floats."""
    _same_answers("stream", _STREAM, at_least=9000)


def test_a_checkout_says_it_runs_its_sources():
    """The suite's own import is the checkout's: pure Python, and the line says so."""
    assert describe().startswith("control path: pure Python (a source checkout")


def test_the_source_digest_follows_what_a_wheel_is_built_from(tmp_path):
    """A build knows the sources it was built from: any change to a package file, the DBC or a
    preset changes the digest; what a build or a run leaves beside them does not."""
    for name in ("gateway/core.py", "emulator/drive.py", "dbc/lashgate.dbc", "config/motion-base-3dof.toml"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(f"# {name}\n")
    info = {"source_digest": source_digest(tmp_path)}
    assert built_from(info, tmp_path)
    (tmp_path / "gateway" / "__pycache__").mkdir()
    (tmp_path / "gateway" / "__pycache__" / "core.cpython-311.pyc").write_bytes(b"\0")
    (tmp_path / "gateway" / "core.cpython-311-x86_64-linux-gnu.so").write_bytes(b"\0")
    (tmp_path / "tests").mkdir()
    (tmp_path / "tests" / "test_x.py").write_text("")
    assert built_from(info, tmp_path)
    for name in ("gateway/core.py", "dbc/lashgate.dbc", "config/motion-base-3dof.toml"):
        original = (tmp_path / name).read_text()
        (tmp_path / name).write_text(original + "# edited\n")
        assert not built_from(info, tmp_path), name
        (tmp_path / name).write_text(original)
        assert built_from(info, tmp_path)
    assert not built_from({"source_digest": None}, tmp_path)
