"""``hardware.drivers`` imports no vendor library and exports a curated, resolvable ``__all__``."""

from __future__ import annotations

import subprocess
import sys


def test_import_is_light_and_exports_resolve():
    code = (
        "import sys, hardware.drivers as d\n"
        "assert 'franky' not in sys.modules and 'pyrealsense2' not in sys.modules\n"
        "assert 'hardware.drivers.franka' not in sys.modules\n"
        "for name in d.__all__: getattr(d, name)\n"
        "assert 'franky' not in sys.modules and 'pyrealsense2' not in sys.modules\n"
        "try:\n    d.nope\nexcept AttributeError as e:\n    assert 'exports:' in str(e)\nelse:\n    raise SystemExit(1)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
