"""The shard reader as a package (python/): installs offline into a fresh venv that has no
crc32c module and reads the golden shard bit for bit; its numpy CRC32C equals Debian's; its
committed protobuf module is what protoc makes of proto/poce/shard.proto.

Usage: python_package_test.py GENERATED_SHARD_PB2 (the build's protoc output)."""
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(REPO, "python"))
from poce_bullet import _crc32c  # noqa: E402

GENERATED = None
GOLDEN = os.path.join(REPO, "data", "golden", "synthetic-v1")
DEBIAN = "/usr/lib/python3/dist-packages"


class NumpyCrc32c(unittest.TestCase):
    def test_the_check_value_and_debians_crc32c_on_every_size_class(self):
        import crc32c  # Debian's python3-crc32c, the reference
        self.assertEqual(_crc32c.crc32c(b"123456789"), 0xE3069283)
        rng = __import__("numpy").random.default_rng(0)
        for n in (0, 1, 7, 8191, 8192, 8193, 65536 + 5, 1 << 20):
            data = rng.integers(0, 256, n, dtype="uint8").tobytes()
            self.assertEqual(_crc32c.crc32c(data), crc32c.crc32c(data), n)
            half = n // 2  # continuing from a previous value, as crc32c.crc32c(data, value)
            self.assertEqual(_crc32c.crc32c(data[half:], _crc32c.crc32c(data[:half])), crc32c.crc32c(data), n)


class CommittedProtobufModule(unittest.TestCase):
    def test_it_is_what_protoc_generates_from_the_proto(self):
        with open(GENERATED, "rb") as a, open(os.path.join(REPO, "python", "poce_bullet", "shard_pb2.py"), "rb") as b:
            self.assertEqual(a.read(), b.read(), "python/poce_bullet/shard_pb2.py is stale: copy " + GENERATED)


class InstallsIntoAFreshVenv(unittest.TestCase):
    def test_offline_install_without_crc32c_reads_the_golden_shard_bit_for_bit(self):
        with tempfile.TemporaryDirectory() as tmp:
            venv = os.path.join(tmp, "venv")
            subprocess.run(["/usr/bin/python3", "-m", "venv", venv], check=True)
            # Debian's numpy, protobuf and wheel, and nothing else of Debian's (no crc32c).
            subset = os.path.join(tmp, "debian-subset")
            os.makedirs(subset)
            for name in os.listdir(DEBIAN):
                if name.split("-")[0] in ("numpy", "google", "protobuf", "wheel"):
                    os.symlink(os.path.join(DEBIAN, name), os.path.join(subset, name))
            site = subprocess.run([os.path.join(venv, "bin", "python"), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                  check=True, capture_output=True, text=True).stdout.strip()
            with open(os.path.join(site, "debian-subset.pth"), "w") as f:
                f.write(subset + "\n")
            source = shutil.copytree(os.path.join(REPO, "python"), os.path.join(tmp, "python"))  # setuptools writes beside it
            pip = [os.path.join(venv, "bin", "pip"), "install", "--no-build-isolation", "--no-index", source]
            quiet_pip = {k: v for k, v in os.environ.items() if not k.startswith("PIP_")}  # no local wheel folders
            done = subprocess.run(pip, capture_output=True, text=True, env={**quiet_pip, "PIP_CONFIG_FILE": os.devnull})
            self.assertEqual(done.returncode, 0, done.stdout + done.stderr)
            python = os.path.join(venv, "bin", "python")
            probe = subprocess.run([python, "-c", "import poce_bullet.shards as s; print(s.__file__); print(s.crc32c.__module__);"
                                    "import crc32c"], capture_output=True, text=True, cwd=tmp)
            lines = probe.stdout.split()
            self.assertTrue(lines and lines[0].startswith(site), probe.stdout + probe.stderr)  # the installed copy
            self.assertEqual(lines[1], "poce_bullet._crc32c")
            self.assertIn("No module named 'crc32c'", probe.stderr)
            no_env = subprocess.run([python, "-c", "import poce_bullet; poce_bullet.make('PointGoal')"], capture_output=True,
                                    text=True, cwd=tmp)  # the reader alone: the tasks say where they come from
            self.assertIn("ImportError: poce_bullet.make needs the _core extension", no_env.stderr)
            for command in ([python, "-m", "poce_bullet", "--digest", GOLDEN + ".shard"],
                            [os.path.join(venv, "bin", "poce-read-shard"), "--digest", GOLDEN + ".shard"]):
                out = subprocess.run(command, capture_output=True, text=True, cwd=tmp)
                self.assertEqual(out.returncode, 0, out.stderr)
                with open(GOLDEN + ".digest") as f:
                    self.assertEqual(out.stdout, f.read())


if __name__ == "__main__":
    GENERATED = sys.argv.pop(1)
    unittest.main()
