"""Atomic file writes: a failed write leaves the old file and no temporary behind."""
from __future__ import annotations

import pytest

from hydronet.errors import FileError, HydronetError
from hydronet.util import atomic_write


def test_success_replaces_the_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "sub" / "out.csv"          # the folder is created
    with atomic_write(target, "the test file") as tmp:
        tmp.write_text("new\n")
    assert target.read_text() == "new\n"
    assert sorted(p.name for p in target.parent.iterdir()) == ["out.csv"]


def test_failure_keeps_the_old_file_and_removes_the_temporary(tmp_path):
    target = tmp_path / "out.csv"
    target.write_text("old\n")
    with pytest.raises(RuntimeError, match="writer broke"):
        with atomic_write(target, "the test file") as tmp:
            tmp.write_text("half")
            raise RuntimeError("writer broke")
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]


def test_a_folder_or_a_file_as_parent_is_a_file_error_naming_the_path(tmp_path):
    with pytest.raises(FileError, match=r"cannot write the test file to .*: it is a directory") as err:
        with atomic_write(tmp_path, "the test file"):
            pass
    assert isinstance(err.value, OSError) and isinstance(err.value, HydronetError)
    (tmp_path / "a_file").write_text("x")
    with pytest.raises(FileError, match=r"a_file/out\.csv"):
        with atomic_write(tmp_path / "a_file" / "out.csv", "the test file"):
            pass


def test_written_files_have_ordinary_permissions(tmp_path):
    target = tmp_path / "r.csv"
    with atomic_write(target, "the test file") as tmp:
        tmp.write_text("x\n")
    assert target.stat().st_mode & 0o777 == 0o644
