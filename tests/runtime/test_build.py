"""The build's command line, as the Makefile reads it (`make build`, `make check-c`): one
set of flags, space-separated, the strict set as the Makefile's host build needs it; and an
extension from in-memory sources, whose folder holds them as given."""

from __future__ import annotations

import pytest

from hovercraft_codegen.runtime.build import build_extension_from, main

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


def test_a_source_changed_in_its_folder_is_written_again_before_the_build(tmp_path):
    """The folder of in-memory sources is named by their hash; a file there that no longer
    holds its text (an edit, a write cut short) is written again, so the build is the one of
    the sources given: the same library, found built, and the text back."""
    files = {"one.c": "int one(void) { return 1; }\n"}
    library = build_extension_from(files, "_one", tmp_path)
    (source,) = (tmp_path / "src").glob("*/one.c")
    source.write_text("this is not C\n")
    assert build_extension_from(files, "_one", tmp_path) == library
    assert source.read_text() == files["one.c"]
