#!/usr/bin/python3
"""The C++ and Python readers against one corpus (tests/reader_corpus.cc writes it): both accept
the valid dataset, both reject every damaged or contract-violating copy, each error naming the
file or the manifest and containing the case's phrase (its field or rule).
Usage: reader_corpus_test.py READER_CORPUS_BINARY SHARDS_BINARY"""
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [os.path.join(HERE, "..", "python")]
from poce_bullet.shards import ShardError, load_shard, read_dataset  # noqa: E402


def python_error(path):
    try:
        read_dataset(path) if os.path.isdir(path) else load_shard(path)
    except ShardError as e:
        return str(e)
    return None


def main():
    corpus_binary, shards = sys.argv[1:3]
    failures = []
    with tempfile.TemporaryDirectory() as out:
        subprocess.run([corpus_binary, out], check=True)
        cases = [line.rstrip("\n").split("\t") for line in open(os.path.join(out, "cases.tsv"))]
        for name, path, phrase in cases:
            cpp = subprocess.run([shards, "verify", path], capture_output=True, text=True)
            py = python_error(path)
            if name == "valid":
                if cpp.returncode != 0 or py is not None:
                    failures.append(f"{name}: the valid dataset is rejected: C++ {cpp.stderr.strip()!r}, Python {py!r}")
                continue
            named = (path, os.path.join(path, "MANIFEST.pbtxt"), os.path.dirname(path))
            for reader, error in (("C++", cpp.stderr if cpp.returncode != 0 else None), ("Python", py)):
                if error is None:
                    failures.append(f"{name}: the {reader} reader accepts it")
                elif phrase not in error or not any(p in error for p in named):
                    failures.append(f"{name}: the {reader} reader's error does not name the file and '{phrase}': {error.strip()}")
        print(f"{len(cases) - 1} damaged cases and the valid dataset through both readers")
    for f in failures:
        print("FAIL", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
