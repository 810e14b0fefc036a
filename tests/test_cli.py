"""The command line: every verb and diagnostic builds its options, and help starts without loading torch (a verb's
module, and a diagnostic's, is imported only when it is the one run)."""

import subprocess
import sys

from phaforce_bench.app.cli import VERBS, build_parser
from phaforce_bench.app.diag import DIAGNOSTICS


def test_every_verb_and_diagnostic_has_its_options():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert list(sub.choices) == list(VERBS)
    diag = next(a for a in sub.choices["diag"]._actions if a.dest == "diagnostic")
    assert list(diag.choices) == list(DIAGNOSTICS)
    for name, p in {**sub.choices, **diag.choices}.items():
        assert p.format_help(), name


def test_help_imports_neither_torch_nor_a_diagnostic():
    code = ("import sys\nfrom phaforce_bench.app.cli import main\n"
            "for argv in (['--help'], ['diag', '--help']):\n"
            "    try:\n        main(argv)\n    except SystemExit:\n        pass\n"
            "loaded = [m for m in sys.modules if m == 'torch' or m.startswith('phaforce_bench.app.diag.')]\n"
            "print(loaded)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"
