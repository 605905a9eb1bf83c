"""Every output path of the `mg` command is checked before any work (`mg: error: ...`, exit 2,
nothing written), and files are written through a temporary file renamed into place."""

import os

import pytest

from mg_envs.errors import UsageError
from training.cli import main
from training.output_paths import check_file, check_folder, write_atomically

READ_ONLY = "/sys/mg-output.json"  # a read-only mount: permissions alone would let root write


@pytest.fixture
def paths(tmp_path):
    """A folder, a file, a link to a file outside, and that outside file."""
    (tmp_path / "folder").mkdir()
    (tmp_path / "file.json").write_text("{}")
    outside = tmp_path / "outside.gif"
    outside.write_bytes(b"keep")
    (tmp_path / "folder" / "link.gif").symlink_to(outside)
    return tmp_path


@pytest.mark.parametrize(
    ("relative", "message"),
    [
        ("folder", "is a folder, not a file"),
        ("folder/link.gif", "is a symbolic link"),
        ("file.json/result.json", "is a file, not a folder"),
    ],
)
def test_a_file_path_that_cannot_take_a_file_is_refused(paths, relative, message):
    with pytest.raises(UsageError, match=message):
        check_file(paths / relative, "--json")


def test_a_device_and_a_read_only_mount_are_refused_and_a_good_path_is_left_untouched(tmp_path):
    with pytest.raises(UsageError, match="is not a regular file"):
        check_file("/dev/full", "--out")
    with pytest.raises(UsageError, match="cannot write in '/sys'"):
        check_file(READ_ONLY, "--json")
    with pytest.raises(UsageError, match="is a file, not a folder"):
        check_folder(__file__, "--out")
    assert check_file(tmp_path / "new" / "deeper" / "rows.json", "--json") == tmp_path / "new" / "deeper" / "rows.json"
    assert list(tmp_path.iterdir()) == []  # the probe file is gone and no folder was made


def test_an_atomic_write_replaces_a_link_without_writing_through_it_and_leaves_nothing_on_failure(paths):
    link = paths / "folder" / "link.gif"
    write_atomically(link, lambda temporary: temporary.write_bytes(b"new"))
    assert not link.is_symlink() and link.read_bytes() == b"new"
    assert (paths / "outside.gif").read_bytes() == b"keep"
    assert oct(link.stat().st_mode & 0o777) == oct(0o666 & ~_umask())

    def fail(temporary):
        temporary.write_bytes(b"half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        write_atomically(paths / "folder" / "other.json", fail)
    assert sorted(p.name for p in (paths / "folder").iterdir()) == ["link.gif"]


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["bench", "env", "--json", "{folder}"], "argument --json: the path"),
        (["bench", "iflow", "--json", "/dev/full"], "is not a regular file"),
        (["eval", "cage", "--json", READ_ONLY], "cannot write in '/sys'"),
        (["eval", "policy", "{folder}", "--json", "{file}/rows.json"], "is a file, not a folder"),
        (["demo", "--out", "{file}"], "argument --out: the path"),
        (["record", "mg/CageReach-v0", "--out", "{folder}/link.gif"], "is a symbolic link"),
        (["record", "mg/CageReach-v0", "--out", "{folder}/strip.gif"], "--out's PNG strip"),
        (["train", "mg/PuckHit-v0", "--algo", "ppo", "--timesteps", "10", "--out", "{file}"], "is a file"),
        (["train", "iflow", "--demos", "d.npy", "--out", "/dev/full"], "is not a regular file"),
        (["train", "grasp-dif", "--out", READ_ONLY], "cannot write in '/sys'"),
        (["eval", "pour", "--json", "{tmp}/file.json.json"], "is a file, not a folder"),  # the figures' folder
        (["eval", "grasp", "--out", "{file}"], "is a file, not a folder"),
        (["eval", "puck-rl", "--json", "{file}/x.json"], "is a file, not a folder"),
    ],
)
def test_every_command_checks_its_output_paths_before_any_work(paths, capsys, argv, message):
    (paths / "folder" / "strip.png").mkdir()  # where `record --out strip.gif` would put its strip
    before = sorted(str(p) for p in paths.rglob("*"))
    values = {"folder": paths / "folder", "file": paths / "file.json", "tmp": paths}
    with pytest.raises(SystemExit) as exit_info:
        main([part.format(**values) for part in argv])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and "Traceback" not in err
    assert err.splitlines()[-1].startswith("mg: error: ") and message in err
    assert sorted(str(p) for p in paths.rglob("*")) == before
