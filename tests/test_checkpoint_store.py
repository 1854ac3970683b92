"""results/checkpoint_store.py: running studies' checkpoints kept out of main's history."""
import subprocess

import pytest

from results.checkpoint_store import REF, Store


def git(repo, *args):
    return subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True, check=True).stdout


@pytest.fixture
def repo(tmp_path):
    git(tmp_path, "init", "-q")
    (tmp_path / "README").write_text("main\n")
    git(tmp_path, "add", "README")
    git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "main")
    return tmp_path


def checkpoint(tmp_path, name, data):
    f = tmp_path / "runs" / name
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_bytes(data)
    return f


def test_the_ref_holds_only_the_last_publish_and_main_never_sees_it(repo, tmp_path):
    pub = repo / "docs" / "results" / "study"
    a, b = pub / "a" / "checkpoints" / "last.pt", pub / "b" / "checkpoints" / "last.pt"
    store = Store(pub)
    first = checkpoint(tmp_path, "a1", b"first checkpoint of a" * 1000)
    store.replace(pub, {a: first, b: checkpoint(tmp_path, "b1", b"b")})
    assert store.fetch(a) == first.read_bytes() and store.fetch(b) == b"b"
    store.replace(pub, {a: checkpoint(tmp_path, "a2", b"second")})  # b finished since
    assert store.fetch(a) == b"second" and store.fetch(b) is None
    assert git(repo, "rev-list", "--count", REF).strip() == "1"  # no history: old checkpoints are unreachable
    blob = git(repo, "hash-object", str(first)).strip()
    reachable = git(repo, "rev-list", "--objects", "--all")
    assert blob not in reachable
    assert git(repo, "ls-tree", "-r", "--name-only", "HEAD").split() == ["README"]  # main is untouched
    other = repo / "docs" / "results" / "other"
    Store(other).replace(other, {other / "x" / "checkpoints" / "last.pt": checkpoint(tmp_path, "x", b"x")})
    assert store.fetch(a) == b"second"  # another study's publish keeps this one's


def test_a_directory_store_and_a_published_dir_outside_a_repository(tmp_path):
    pub, where = tmp_path / "pub" / "study", tmp_path / "store"
    assert Store(pub).directory == tmp_path / "pub" / ".stepwise-checkpoints"  # in no repository: beside it
    store = Store(pub, where)
    ck = pub / "r" / "checkpoints" / "last.pt"
    store.replace(pub, {ck: checkpoint(tmp_path, "r", b"r")})
    assert (where / "study" / "r" / "checkpoints" / "last.pt").read_bytes() == b"r" and store.fetch(ck) == b"r"
    store.replace(pub, {})
    assert store.fetch(ck) is None


@pytest.mark.parametrize("kind", ["ref", "directory"])
def test_a_runs_pool_is_listed_below_its_folder_and_dropped_when_a_publish_leaves_it_out(repo, tmp_path, kind):
    pub = repo / "docs" / "results" / "study"
    store = Store(pub, tmp_path / "store" if kind == "directory" else None)
    run = pub / "r"
    files = {run / "checkpoints" / "last.pt": checkpoint(tmp_path, "ck", b"ck"),
             run / "pool" / "attackers_1.pt": checkpoint(tmp_path, "a1", b"a1"),
             run / "pool" / "defenders_2.pt": checkpoint(tmp_path, "d2", b"d2")}
    store.replace(pub, files)
    assert store.below(run / "pool") == [run.resolve() / "pool" / "attackers_1.pt", run.resolve() / "pool" / "defenders_2.pt"]
    assert store.fetch(run / "pool" / "defenders_2.pt") == b"d2"
    del files[run / "pool" / "attackers_1.pt"]  # pruned by the run since
    store.replace(pub, files)
    assert store.below(run / "pool") == [run.resolve() / "pool" / "defenders_2.pt"]
    assert store.fetch(run / "pool" / "attackers_1.pt") is None
    assert store.below(pub / "other") == []
