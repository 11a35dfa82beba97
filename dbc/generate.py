"""Write the files generated from the protocols' descriptions (gateway/protocol/native.py and the
other message modules): dbc/lashgate.dbc, the native protocol with the records the gateway writes
into its own recordings (gateway/protocol/recording.py), and gateway/protocol/wire_functions.py,
the codec's pack and unpack functions of every built-in protocol (gateway/protocol/codegen.py).

`python dbc/generate.py` rewrites both; `--check` only says whether they are current (exit 1 if
one is not). The test suite checks that the checked-in files are what this script produces.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gateway.protocol import codegen  # noqa: E402
from gateway.protocol.dbc import render  # noqa: E402
from gateway.protocol.native import NATIVE  # noqa: E402
from gateway.protocol.recording import RECORDING  # noqa: E402

DBC_PATH = Path(__file__).with_name("lashgate.dbc")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python dbc/generate.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="only say whether the files are current (exit 1 if not)")
    args = ap.parse_args(argv)
    outdated = 0
    for path, text, encoding in ((DBC_PATH, render(NATIVE, RECORDING), "ascii"),
                                 (codegen.GENERATED_PATH, codegen.module_source(codegen.built_in_protocols()), "utf-8")):
        if args.check:
            current = path.exists() and path.read_text(encoding=encoding) == text
            outdated += not current
            sys.stdout.write(f"{path} is {'current' if current else 'out of date'}\n")
        else:
            path.write_text(text, encoding=encoding)
            sys.stdout.write(f"wrote {path}\n")
    return 1 if outdated else 0


if __name__ == "__main__":
    raise SystemExit(main())
