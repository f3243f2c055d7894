"""The one bounded reader of users' files (compiler/_files.py)."""

import os

import pytest

from cellsynth.compiler import InputFileError, MazeError, check_input, load_maze, read_input
from cellsynth.compiler._maze import MAX_GENERATED_NODES, check_generated


def test_a_small_text_file_is_read(tmp_path):
    (tmp_path / "m.json").write_text("{}\n")
    assert read_input(tmp_path / "m.json", "maze") == "{}\n"


@pytest.mark.parametrize("make, kind", [
    (lambda p: os.mkfifo(p), "a pipe"),
    (lambda p: p.mkdir(), "a folder"),
])
def test_only_regular_files_are_read(tmp_path, make, kind):
    path = tmp_path / "x"
    make(path)
    with pytest.raises(InputFileError, match=rf"^maze '.*x' is not a regular file \({kind}\); "
                                             r"give a file$"):
        read_input(path, "maze")


def test_a_device_is_refused_without_reading_it():
    with pytest.raises(InputFileError, match=r"^netlist '/dev/zero' is not a regular file "
                                             r"\(a device\)"):
        read_input("/dev/zero", "netlist")


def test_the_size_is_bounded_before_reading(tmp_path):
    path = tmp_path / "big.json"
    path.write_bytes(b" " * 2001)
    with pytest.raises(InputFileError, match=r"^maze '.*big.json' is 2 kB; cellsynth reads "
                                             r"input files of at most 2 kB$"):
        read_input(path, "maze", limit=2000)
    check_input(path, "maze", limit=2001)          # at the limit: fine


def test_not_utf8_and_missing_files_are_one_line(tmp_path):
    (tmp_path / "b.toml").write_bytes(b"\xff\xfe")
    with pytest.raises(InputFileError, match=r"is not UTF-8 text \(byte 0\)$"):
        read_input(tmp_path / "b.toml", "scenario")
    with pytest.raises(InputFileError, match=r"cannot be read: No such file or directory$"):
        read_input(tmp_path / "none.toml", "scenario")


def test_the_maze_loader_reads_through_it(tmp_path):
    with pytest.raises(MazeError, match=r"^maze '/dev/zero' is not a regular file"):
        load_maze("/dev/zero")


def test_generators_are_bounded_before_building():
    check_generated(MAX_GENERATED_NODES, "a maze")
    with pytest.raises(MazeError, match=r"^a maze has 1,000,001 nodes; cellsynth generates "
                                        r"mazes of at most 1,000,000 nodes$"):
        check_generated(MAX_GENERATED_NODES + 1, "a maze")
