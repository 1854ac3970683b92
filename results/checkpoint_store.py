"""Where a running study's checkpoints go when it is published: not into main's history.

`results.publish --resumable` puts unfinished runs' checkpoints/last.pt (and a self-play run's
pool/ snapshots) in a store keyed by the published path (docs/results/<study>/<run>/checkpoints/last.pt);
`results.restore` takes them back. Two kinds of store:

- a git ref (the default, `refs/stepwise/checkpoints` of the repository that holds the published
  directory): one parentless commit holding every study's current checkpoints, replaced at each
  publish, so the checkpoints a later publish drops become unreachable and `git gc` removes them.
  A clone of main does not fetch it; carry it with
      git push <remote> refs/stepwise/checkpoints          (force: it has no history to keep)
      git fetch <remote> +refs/stepwise/checkpoints:refs/stepwise/checkpoints
- a directory (`--store DIR`): the same paths below DIR, for rsync or a shared disk; for a
  published directory in no repository, `.stepwise-checkpoints/` beside it unless told.
"""
from __future__ import annotations

import os
import subprocess
import tempfile
from pathlib import Path
from typing import Dict, List, Optional

REF = "refs/stepwise/checkpoints"
LOCAL = ".stepwise-checkpoints"  # the store beside a published directory that is in no repository


class StoreError(RuntimeError):
    """The store cannot be used: the message says why."""


def _git(root: Path, *args, env=None, data: Optional[bytes] = None) -> bytes:
    res = subprocess.run(["git", "-C", str(root), *args], input=data, capture_output=True,
                         env={**os.environ, **(env or {})})
    if res.returncode != 0:
        raise StoreError(f"git {' '.join(args[:2])}: {res.stderr.decode(errors='replace').strip()[:300]}")
    return res.stdout


class Store:
    """Checkpoints by key (a path relative to the repository's top level or the store directory)."""

    def __init__(self, published: Path, directory: Optional[Path] = None):
        published = Path(published).resolve()
        self.directory = Path(directory).resolve() if directory else None
        self.root = None
        if self.directory is None:
            try:
                near = next(p for p in (published, *published.parents) if p.is_dir())  # DST may not exist yet
                self.root = Path(_git(near, "rev-parse", "--show-toplevel").decode().strip())
            except (StoreError, FileNotFoundError):  # no repository: a directory beside the published one
                self.directory = published.parent / LOCAL
        self.top = self.root if self.root is not None else published.parent  # keys are relative to it
        self._listing = None  # the ref's files, listed once per store until replace() changes them

    def key(self, path: Path) -> str:
        """path (below the published directory) as the store's key."""
        return str(Path(path).resolve().relative_to(self.top))

    def _ref_files(self) -> Dict[str, str]:
        """key -> blob id of every file the ref holds (none before the first publish)."""
        if self._listing is None:
            self._listing = self._list_ref()
        return self._listing

    def _list_ref(self) -> Dict[str, str]:
        try:
            listing = _git(self.root, "ls-tree", "-r", "-z", REF)
        except StoreError:
            return {}
        out = {}
        for item in listing.decode().split("\0"):
            if item:
                meta, name = item.split("\t", 1)
                out[name] = meta.split()[2]
        return out

    def replace(self, prefix: Path, files: Dict[Path, Path]) -> int:
        """Make the store hold exactly `files` (published path -> file to store) below prefix,
        leaving other studies' checkpoints as they are; returns the bytes stored."""
        pre = self.key(prefix).rstrip("/") + "/"
        size = sum(src.stat().st_size for src in files.values())
        if self.directory is not None:
            keep = {self.key(p) for p in files}
            for old in self.below(prefix):
                if self.key(old) not in keep:
                    (self.directory / self.key(old)).unlink()
            for dst, src in files.items():
                out = self.directory / self.key(dst)
                out.parent.mkdir(parents=True, exist_ok=True)
                tmp = out.with_name(out.name + ".tmp")
                tmp.write_bytes(src.read_bytes())
                os.replace(tmp, out)
            return size
        entries = {k: v for k, v in self._ref_files().items() if not k.startswith(pre)}
        for dst, src in files.items():
            entries[self.key(dst)] = _git(self.root, "hash-object", "-w", str(src)).decode().strip()
        with tempfile.TemporaryDirectory() as tmp:
            env = {"GIT_INDEX_FILE": str(Path(tmp) / "index")}
            if entries:
                lines = "".join(f"100644 {sha}\t{k}\n" for k, sha in sorted(entries.items()))
                _git(self.root, "update-index", "--add", "--index-info", env=env, data=lines.encode())
            tree = _git(self.root, "write-tree", env=env).decode().strip()
        commit = _git(self.root, "commit-tree", tree, "-m", "stepwise: running studies' checkpoints",
                      env={"GIT_AUTHOR_NAME": "stepwise", "GIT_AUTHOR_EMAIL": "stepwise@localhost",
                           "GIT_COMMITTER_NAME": "stepwise", "GIT_COMMITTER_EMAIL": "stepwise@localhost"})
        _git(self.root, "update-ref", REF, commit.decode().strip())
        self._listing = None
        return size

    def below(self, folder: Path) -> List[Path]:
        """The published paths of the files stored below folder (a published path), sorted."""
        pre = self.key(folder).rstrip("/") + "/"
        if self.directory is not None:
            found = sorted(str(f.relative_to(self.directory)) for f in (self.directory / pre).rglob("*")
                           if f.is_file()) if (self.directory / pre).exists() else []
        else:
            found = sorted(k for k in self._ref_files() if k.startswith(pre))
        return [self.top / k for k in found]

    def fetch(self, path: Path) -> Optional[bytes]:
        """The stored file for published path, or None."""
        key = self.key(path)
        if self.directory is not None:
            f = self.directory / key
            return f.read_bytes() if f.exists() else None
        sha = self._ref_files().get(key)
        return None if sha is None else _git(self.root, "cat-file", "blob", sha)
