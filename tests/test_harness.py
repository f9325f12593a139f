"""The test harness and provenance's git state: a missing system package skips (or fails
under CI), and ``git_state`` tells a clean tree from an edited one, in a repository the
test makes (so the suite passes in a copy without ``.git``)."""
import subprocess

import pytest

from conftest import require_system_packages
from pvdse_helpers.provenance import git_state


def test_missing_system_package_skips_outside_ci_and_fails_under_ci(monkeypatch):
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match="apt-get install chromium"):
        require_system_packages(["/usr/bin/chromium"], "chromium")
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="needs /usr/bin/chromium"):
        require_system_packages(["/usr/bin/chromium"], "chromium")
    require_system_packages([], "chromium")          # nothing missing: nothing happens


def _git(root, *args):
    subprocess.run(["git", "-C", str(root), *args], check=True, capture_output=True,
                   env={"GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@example.invalid",
                        "GIT_COMMITTER_NAME": "t", "GIT_COMMITTER_EMAIL": "t@example.invalid",
                        "HOME": str(root), "PATH": "/usr/bin:/bin"})


def test_git_state_clean_edited_and_outside_a_repository(tmp_path):
    repo = tmp_path / "repo"
    repo.mkdir()
    _git(repo, "init", "-q")
    (repo / "a.txt").write_text("one\n")
    _git(repo, "add", "a.txt")
    _git(repo, "commit", "-qm", "first")
    clean = git_state(repo)
    assert clean["dirty"] is False and len(clean["sha"]) == 40
    (repo / "a.txt").write_text("two\n")             # a committed file edited
    edited = git_state(repo)
    assert edited["dirty"] is True and edited["sha"] == clean["sha"]
    (repo / "a.txt").write_text("one\n")
    (repo / "new.txt").write_text("untracked\n")     # untracked files do not count
    assert git_state(repo)["dirty"] is False
    outside = tmp_path / "plain"
    outside.mkdir()
    assert git_state(outside) == {"sha": None, "dirty": None}
