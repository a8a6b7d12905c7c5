"""The build's command line, as the Makefile reads it (`make build`, `make check-c`): one
set of flags, space-separated, the strict set as the Makefile's host build needs it."""

from __future__ import annotations

import pytest

from hovercraft_codegen.runtime.build import main

STRICT = "-std=c99 -Wall -Wextra -Werror -pedantic -O2"  # the checked-in C's host check


def test_the_strict_flags_are_printed_on_one_line(capsys):
    assert main(["--flags", "strict"]) == 0
    assert capsys.readouterr().out == STRICT + "\n"


def test_embedded_is_strict_and_then_the_cortex_m4_flags(capsys):
    main(["--flags", "embedded"])
    line = capsys.readouterr().out
    assert line.startswith(STRICT + " ") and "-mcpu=cortex-m4" in line and line.endswith("\n")


@pytest.mark.parametrize("argv", [[], ["--flags", "nonsense"]])
def test_a_missing_or_unknown_set_is_a_usage_error(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2 and "--flags" in capsys.readouterr().err


def test_the_help_names_the_command_and_says_what_it_prints(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    text = capsys.readouterr().out
    assert info.value.code == 0
    assert text.startswith("usage: python -m hovercraft_codegen.runtime.build [-h] --flags")
    assert "Print one set of BuildConfig's flags, space-separated (for the Makefile)." in text
