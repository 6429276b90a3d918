"""tfs.files: atomic writes leave the old file or the new one, never a part; inputs are read bounded."""

import os
import subprocess
import sys
import textwrap

import pytest

from tfs.files import (TEMP_PREFIX, InputFileError, OutputPathError, atomic_path, atomic_write, ensure_folder,
                       load_json, read_text, refuse_overwriting, same_file)
from tfs.io_csv import write_csv


def leftovers(folder):
    return [p.name for p in folder.iterdir() if p.name.startswith(TEMP_PREFIX)]


def test_atomic_write_replaces_the_file(tmp_path):
    target = tmp_path / "a.txt"
    target.write_text("old")
    atomic_write(target, "new")
    assert target.read_text() == "new" and leftovers(tmp_path) == []


def test_a_failure_mid_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "a.txt"
    target.write_text("old content")
    with pytest.raises(RuntimeError, match="disk gone"):
        with atomic_path(target) as tmp:
            tmp.write_text("half of the new")
            raise RuntimeError("disk gone")
    assert target.read_text() == "old content"
    assert leftovers(tmp_path) == []


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    from tfs.datasets import bundled
    from tfs.app.main import main

    out = tmp_path_factory.mktemp("model") / "m.json"
    assert main(["fit", str(bundled("ADL007DR2angles.csv")), "-o", str(out)]) == 0
    return out


def _write_under_size_limit(tmp_path, statement: str) -> subprocess.CompletedProcess:
    """Run ``statement`` in a child process whose files may not grow past 4 kB (RLIMIT_FSIZE: the kernel's
    'file too large', as on a full disk)."""
    code = textwrap.dedent(f"""
        import resource, numpy as np
        from tfs.io_csv import write_csv
        from tfs.model import load_model, save_model
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))
        try:
            {statement}
        except OSError as exc:
            print("refused:", exc.errno)
    """)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, PYTHONPATH=os.getcwd()))


def test_a_file_size_limit_leaves_the_old_model_intact(tmp_path, model_file):
    target = tmp_path / "good.json"
    target.write_bytes(model_file.read_bytes())
    before = target.read_bytes()
    out = _write_under_size_limit(tmp_path, f"save_model(load_model({str(target)!r}), {str(target)!r})")
    assert "refused: 27" in out.stdout, out.stderr  # EFBIG
    assert target.read_bytes() == before and leftovers(tmp_path) == []


def test_a_file_size_limit_leaves_the_old_csv_intact(tmp_path):
    target = tmp_path / "plan.csv"
    target.write_text("time,a\n0.0,1.0\n")
    before = target.read_bytes()
    out = _write_under_size_limit(tmp_path, f"write_csv({str(target)!r}, {{'a': np.zeros(10**5)}}, "
                                            "time_s=np.arange(10**5) / 100.0)")
    assert "refused: 27" in out.stdout, out.stderr
    assert target.read_bytes() == before and leftovers(tmp_path) == []


def test_the_folder_must_exist_and_is_never_created(tmp_path):
    with pytest.raises(OutputPathError, match="does not exist"):
        atomic_write(tmp_path / "no" / "such" / "x.txt", "x")
    assert not (tmp_path / "no").exists()
    with pytest.raises(OutputPathError, match="is a folder"):
        atomic_write(tmp_path, "x")
    with pytest.raises(OutputPathError, match="parent folder"):
        ensure_folder(tmp_path / "no" / "such")
    assert ensure_folder(tmp_path / "new").is_dir()


def test_a_symlink_target_is_written_through(tmp_path):
    real = tmp_path / "real.csv"
    real.write_text("old")
    link = tmp_path / "link.csv"
    link.symlink_to(real)
    write_csv(link, {"a": [1.0, 2.0]}, time_s=[0.0, 0.1])
    assert link.is_symlink() and real.read_text().startswith("time,a")


def test_same_file_sees_hard_and_symbolic_links(tmp_path):
    a = tmp_path / "a"
    a.write_text("x")
    os.link(a, tmp_path / "hard")
    (tmp_path / "soft").symlink_to(a)
    assert same_file(a, tmp_path / "hard") and same_file(a, tmp_path / "soft") and same_file(a, str(a))
    assert not same_file(a, tmp_path / "missing")
    with pytest.raises(OutputPathError, match="-o .*hard is the input MODEL"):
        refuse_overwriting([("-o", tmp_path / "hard")], [("MODEL", a)])
    refuse_overwriting([("-o", tmp_path / "other")], [("MODEL", a)])


def test_read_text_is_bounded_and_names_bad_bytes(tmp_path):
    p = tmp_path / "x.csv"
    p.write_bytes(b"time,a\n0,1\n" * 1000)
    with pytest.raises(InputFileError, match="more than"):
        read_text(p, max_bytes=1000)
    p.write_bytes(b"time,a\n0,1\n1,\xe9\n")
    with pytest.raises(InputFileError, match=r"byte 0xe9 at line 3 .*not UTF-8; save the file as UTF-8"):
        read_text(p)
    p.write_bytes(b"\xef\xbb\xbftime,a\n")
    assert read_text(p) == "time,a\n"  # a byte-order mark is stripped


def test_an_endless_stream_is_not_read_whole():
    with pytest.raises(InputFileError, match="binary data"):
        read_text("/dev/zero")


def test_load_json_refuses_deep_nesting_and_non_finite_numbers(tmp_path):
    p = tmp_path / "m.json"
    p.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(InputFileError, match="nested too deeply"):
        load_json(p, what="model file")
    p.write_text('{"a": NaN}')
    with pytest.raises(InputFileError, match="NaN in the model file"):
        load_json(p, what="model file")
    p.write_text('{"a": ')
    with pytest.raises(InputFileError, match="not valid JSON .* line 1"):
        load_json(p)


def test_a_device_is_written_in_place_not_replaced():
    atomic_write(os.devnull, "discarded")
    assert os.path.exists(os.devnull) and not os.path.isfile(os.devnull)  # still the character device
