"""How the docs' shell blocks are read: fences, annotations, continuation lines,
here-documents, console prompts; and which commands run in the test's process."""

from __future__ import annotations

import textwrap

import pytest

from tests.docs.in_process import argv_of, needs_one_shell
from tests.docs.shell_blocks import Command, blocks_of

PAGE = textwrap.dedent("""\
    # A page

    ```sh
    uv run armhand arm cntl on --connect tcp/127.0.0.1:7447   # CNTL ON
    uv run armhand arm mov 2000 0 0 0 0 0   # exits 1: out of reach

    # a comment line is no command
    uv run armhand kin fk 0 30 100 \\
      0 45 0 --local
    ```

    <!-- not run: needs the real arm -->
    ```bash
    uv run armhand serve arm --port /dev/ttyS0
    ```

    ```console
    $ uv run armhand hz arm/state   # runs forever
    arm/state  rate 29.5 Hz
    ```

    ```python
    print("not a shell block")
    ```

    ```sh
    cat > wave.toml <<'EOF'
    name = "wave"
    EOF
    uv run armhand monitor --duration 4 &
    wait
    ```
    """)


@pytest.fixture
def blocks(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(PAGE)
    return blocks_of(page)


def test_blocks_commands_and_annotations(blocks):
    assert [b.line for b in blocks] == [3, 13, 17, 26]
    first, hardware, console, heredoc = blocks
    assert [(c.line, c.expected, c.forever) for c in first.commands] == [(4, 0, False), (5, 1, False), (8, 0, False)]
    assert first.commands[2].text == "uv run armhand kin fk 0 30 100 \\\n  0 45 0 --local"
    assert hardware.not_run == "needs the real arm" and first.not_run is None
    assert console.commands == (Command("uv run armhand hz arm/state   # runs forever", 18, 0, True),)
    assert heredoc.commands[0].text == "cat > wave.toml <<'EOF'\nname = \"wave\"\nEOF"
    assert [c.text for c in heredoc.commands[1:]] == ["uv run armhand monitor --duration 4 &", "wait"]


def test_a_not_run_mark_needs_its_reason(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("<!-- not run -->\n```sh\nuv run armhand demo\n```\n")
    with pytest.raises(ValueError, match="with a reason"):
        blocks_of(page)


def test_an_unclosed_block_is_refused(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("```sh\nuv run armhand demo\n")
    with pytest.raises(ValueError, match="never closed"):
        blocks_of(page)


def test_which_commands_run_in_process(blocks):
    first, _, console, heredoc = blocks
    endpoint = "tcp/127.0.0.1:40000"
    assert argv_of(first.commands[0], endpoint) == ["arm", "cntl", "on", "--connect", endpoint]
    assert argv_of(first.commands[2], endpoint) is None  # a continuation line: bash
    assert argv_of(console.commands[0], endpoint) is None  # long-running
    shell = [Command(text, 1) for text in ("echo '{}' | uv run armhand hand move -", "X=1 uv run armhand state",
                                           "uv run armhand monitor --duration 2", "uv run armhand state > out")]
    assert [argv_of(c, endpoint) for c in shell] == [None] * 4
    assert argv_of(Command("uv run armhand echo '**' --count 1", 1), endpoint) == ["echo", "**", "--count", "1"]
    assert needs_one_shell(heredoc) and not needs_one_shell(first)
