"""Every shell command the README gives exists as written: ``make`` targets are in the Makefile, scripts and
files are in the repository, and each Python entry point accepts the command's own arguments (run in-process
with ``--help`` appended: option names, types and choices given before it are parsed, and nothing runs). The bench
scripts' real runs are ``tests/test_bench_scripts.py``; the Python blocks are ``tests/test_readme.py``.
"""

import contextlib
import io
import re
import runpy
import shlex
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
#: fenced blocks that hold shell commands: no language, or a shell one
SHELL_BLOCKS = re.findall(r"^```(?:sh|bash|console|shell)?\n(.*?)^```", README, flags=re.S | re.M)
#: inline code spans that are commands
INLINE = re.findall(r"`((?:make [a-z]|python3? (?:-m |bench/|tests/)|uav-threat-bench |sh train/)[^`]*)`", README)
ENTRY_POINTS = {"uav-threat-bench": "baselines.bench.benchmark"}
COMMAND = re.compile(r"(make|python3?|\.venv/bin/python|uav-threat-bench|sh)\b")


def _commands() -> list[str]:
    """Each distinct command of the README's shell blocks and inline spans, placeholders (``...``) left out."""
    out = []
    for block in SHELL_BLOCKS:
        text = block.replace("\\\n", " ")
        for line in text.splitlines():
            line = line.strip().removeprefix("$ ")
            out.append(re.split(r"\s+#", line)[0].strip())
    out += [" ".join(span.split()) for span in INLINE]
    return sorted({c for c in out if COMMAND.match(c) and "..." not in c and "…" not in c})


COMMANDS = _commands()


def test_the_readme_gives_commands():
    assert any(c.startswith("make test") for c in COMMANDS) and any(c.startswith("make demo") for c in COMMANDS)


@pytest.mark.filterwarnings("ignore:.*found in sys.modules after import of package:RuntimeWarning")
@pytest.mark.parametrize("command", COMMANDS)
def test_readme_command_exists_as_written(command, monkeypatch):
    words = shlex.split(command)
    head, args = words[0], words[1:]
    if head == "make":
        targets = set(re.findall(r"^([a-z][\w-]*):", (ROOT / "Makefile").read_text(), flags=re.M))
        for target in (a for a in args if "=" not in a and not a.startswith("-")):
            assert target in targets, f"make {target}: no such target"
        return
    if head == "sh":
        assert (ROOT / args[0]).is_file(), f"{args[0]} is not in the repository"
        return
    if head in ENTRY_POINTS:
        module = ENTRY_POINTS[head]
    elif args[0] == "-m":
        module, args = args[1], args[2:]
    else:  # python path/to/script.py ...
        assert (ROOT / args[0]).is_file(), f"{args[0]} is not in the repository"
        module = None
    out = io.StringIO()
    argv = [module or args[0], *(a for a in (args if module else args[1:]) if a != "--help"), "--help"]
    with monkeypatch.context() as patch, contextlib.redirect_stdout(out), pytest.raises(SystemExit) as exit_:
        patch.setattr(sys, "argv", argv)
        patch.chdir(ROOT)
        if module:
            runpy.run_module(module, run_name="__main__", alter_sys=True)
        else:  # as `python path/script.py` does, the script's folder first on the path
            patch.syspath_prepend(str((ROOT / args[0]).parent))
            runpy.run_path(str(ROOT / args[0]), run_name="__main__")
    assert exit_.value.code in (0, None), f"{command}: exit {exit_.value.code}"
    assert "usage:" in out.getvalue().lower(), f"{command}: no usage printed"
