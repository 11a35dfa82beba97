"""Write dbc/lashgate.dbc from the native protocol's description (gateway/protocol/native.py),
with the records the gateway writes into its own recordings (gateway/protocol/recording.py).

`python dbc/generate.py` rewrites the file; the test suite checks that the checked-in file is
what this script produces.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gateway.protocol.dbc import render  # noqa: E402
from gateway.protocol.native import NATIVE  # noqa: E402
from gateway.protocol.recording import RECORDING  # noqa: E402

DBC_PATH = Path(__file__).with_name("lashgate.dbc")


def main() -> None:
    DBC_PATH.write_text(render(NATIVE, RECORDING), encoding="ascii")
    sys.stdout.write(f"wrote {DBC_PATH}\n")


if __name__ == "__main__":
    main()
