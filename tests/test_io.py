"""Write, then rename: a disk that fills up or a kill during a write leaves the previous file whole and no stray
temporary file (every table, summary, record and run.json is written this way)."""

import errno
import json
import os

import pytest

from phaforce_bench.lib import io
from phaforce_bench.reporting.tables import Table, write_tables


def test_a_full_disk_during_a_write_leaves_the_previous_file_whole(tmp_path, monkeypatch):
    path = tmp_path / "run.json"
    io.atomic_write_json(path, {"jobs": 1})
    real_fsync = os.fsync

    def full_disk(fd):  # the data went to the temporary file; the disk fills before it is safe
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(io.os, "fsync", full_disk)
    with pytest.raises(OSError, match="No space left"):
        io.atomic_write_json(path, {"jobs": 2, "more": "x" * 10_000})
    monkeypatch.setattr(io.os, "fsync", real_fsync)
    assert json.loads(path.read_text()) == {"jobs": 1} and sorted(p.name for p in tmp_path.iterdir()) == ["run.json"]


def test_a_kill_during_a_table_write_leaves_every_earlier_table_whole(tmp_path, monkeypatch):
    table = Table("main", "c", ["Method", "SR"], csv_columns=["method", "sr"])
    table.add(["DP", "70"], {"method": "dp", "sr": 70})
    write_tables([table], tmp_path)
    before = {p.name: p.read_text() for p in tmp_path.iterdir()}
    calls = []

    def killed(src, dst):  # the second rename of the rewrite is where the kill lands
        calls.append(dst)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real_replace(src, dst)
    real_replace = os.replace
    monkeypatch.setattr(io.os, "replace", killed)
    table.cells[0]["markdown"] = table.cells[0]["latex"] = ["DP", "75"]
    table.values[0]["sr"] = 75
    with pytest.raises(KeyboardInterrupt):
        write_tables([table], tmp_path)
    after = {p.name: p.read_text() for p in tmp_path.iterdir()}
    assert set(after) == set(before)  # no temporary file left
    assert "75" in after["main.md"] and after["main.csv"] == before["main.csv"]  # one new, the rest as they were


def test_atomically_written_files_get_the_umask_s_mode_not_mkstemp_s_0600(tmp_path):
    import os

    old = os.umask(0o022)
    try:
        io.atomic_write_text(tmp_path / "a.json", "{}")
        (tmp_path / "b.json").write_text("{}")  # what any other output gets
    finally:
        os.umask(old)
    assert (tmp_path / "a.json").stat().st_mode & 0o777 == (tmp_path / "b.json").stat().st_mode & 0o777 == 0o644
