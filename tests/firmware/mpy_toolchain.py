"""Find, unpack and build MicroPython from a source beside the project (never in the repo).

The source is a MicroPython checkout or a ``micropython-<commit>-src.tar.gz`` (the trimmed,
MIT-licensed tarball in ``shared/toolchains/``). It is looked for, in order:

1. ``$PALP_MICROPYTHON_SRC``: a checkout directory (with ``py/`` and ``ports/``) or a tarball;
2. ``<repo>/../shared/toolchains/micropython-*-src.tar.gz``;
3. ``/work/shared/toolchains/micropython-*-src.tar.gz``.

Everything built goes to a cache outside the repo, ``$PALP_MICROPYTHON_CACHE`` or
``~/.cache/palp-micropython/<source key>/`` (``src/`` for an unpacked tarball, ``build-*/`` for
each target), reused while present. Builds hold a file lock, so tests and benchmarks running at
the same time build once. A failed build raises :class:`BuildError` with the tail of its log.

Used by ``tests/firmware/test_fw_unix_port.py``, ``tests/firmware/test_fw_qemu.py`` and
``benchmarks/bench_firmware_qemu.py``.
"""
from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import subprocess
import tarfile
import time
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FIRMWARE = ROOT / "firmware"
QEMU_DATA = ROOT / "benchmarks" / "qemu"

ENV_SRC = "PALP_MICROPYTHON_SRC"
ENV_CACHE = "PALP_MICROPYTHON_CACHE"
TARBALL_GLOB = "micropython-*-src.tar.gz"

# docs/TARGETS.md, "Measuring the firmware on a Cortex-M": the unix port without the
# parts that need libraries or submodules (x86-64 keeps the native and viper emitters).
UNIX_MAKE_ARGS = ["VARIANT=standard", "MICROPY_PY_FFI=0", "MICROPY_PY_BTREE=0", "MICROPY_PY_SSL=0",
                  "MICROPY_SSL_AXTLS=0", "MICROPY_SSL_MBEDTLS=0", "FROZEN_MANIFEST="]

# qemu boards: the two in the source, plus an M4F board whose folder is ours
# (benchmarks/qemu/boards/MPS2_AN386, a make fragment; qemu 7.2 has the mps2-an386 machine).
QEMU_BOARDS = {
    "MPS2_AN500": {"machine": "mps2-an500", "cpu": "Cortex-M7 (double-precision FPU)", "board_dir": None},
    "MPS2_AN386": {"machine": "mps2-an386", "cpu": "Cortex-M4F (single-precision FPU)",
                   "board_dir": QEMU_DATA / "boards" / "MPS2_AN386"},
}

HOW_TO_POINT = (f"set {ENV_SRC} to a MicroPython checkout (a directory with py/ and ports/, e.g. "
                f"`git clone https://github.com/micropython/micropython`) or to a {TARBALL_GLOB}, "
                f"or put the tarball in {ROOT.parent / 'shared' / 'toolchains'}/")


class SourceMissing(Exception):
    """No MicroPython source was found (a user's machine): callers skip."""


class BuildError(Exception):
    """The source is there but a build failed: callers fail."""


def require_tools() -> bool:
    """PALP_REQUIRE_MICROPYTHON=1 (the README's test command) turns missing tools into failures."""
    return os.environ.get("PALP_REQUIRE_MICROPYTHON") == "1"


def _tarball_candidates() -> list[Path]:
    out = []
    for folder in (ROOT.parent / "shared" / "toolchains", Path("/work/shared/toolchains")):
        out += sorted(folder.glob(TARBALL_GLOB)) if folder.is_dir() else []
    return out


def locate_source() -> Path:
    """The source: a checkout directory or a tarball. Raises SourceMissing."""
    env = os.environ.get(ENV_SRC)
    if env:
        p = Path(env).expanduser()
        if p.is_dir() and (p / "py").is_dir() and (p / "ports").is_dir():
            return p.resolve()
        if p.is_file() and p.name.endswith(".tar.gz"):
            return p.resolve()
        # pointed somewhere explicitly and it is wrong: that is an error, not a skip
        raise BuildError(f"{ENV_SRC}={env} is neither a MicroPython checkout (py/, ports/) nor a .tar.gz")
    cands = _tarball_candidates()
    if cands:
        return cands[0]
    raise SourceMissing(f"no MicroPython source found: {HOW_TO_POINT}")


def cache_root() -> Path:
    env = os.environ.get(ENV_CACHE)
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "palp-micropython"


def _source_key(src: Path) -> str:
    if src.is_file():
        h = hashlib.sha256(src.read_bytes()).hexdigest()[:10]
        stem = src.name[: -len(".tar.gz")]
        return f"{stem}-{h}"
    return "checkout-" + hashlib.sha256(str(src).encode()).hexdigest()[:10]


@contextmanager
def _locked(path: Path):
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


class Toolchain:
    """One MicroPython source and its cache of builds."""

    def __init__(self, src: Path | None = None):
        self.origin = src or locate_source()
        self.cache = cache_root() / _source_key(self.origin)
        self.cache.mkdir(parents=True, exist_ok=True)
        self._src: Path | None = self.origin if self.origin.is_dir() else None
        self.build_seconds: dict[str, float] = {}

    # ------------------------------------------------------------------ source
    @property
    def src(self) -> Path:
        if self._src is None:
            self._src = self._unpack()
        return self._src

    def _unpack(self) -> Path:
        dest = self.cache / "src"
        with _locked(self.cache / ".lock"):
            if not (dest / ".complete").is_file():
                tmp = self.cache / "src.partial"
                shutil.rmtree(tmp, ignore_errors=True)
                shutil.rmtree(dest, ignore_errors=True)
                tmp.mkdir(parents=True)
                with tarfile.open(self.origin) as tf:
                    tf.extractall(tmp, filter="data")
                # the tarball holds one top folder (micropython-<commit>/)
                tops = [p for p in tmp.iterdir() if p.is_dir()]
                top = tops[0] if len(tops) == 1 and not (tmp / "py").is_dir() else tmp
                top.rename(dest) if top != tmp else tmp.rename(dest)
                shutil.rmtree(tmp, ignore_errors=True)
                (dest / ".complete").write_text(str(self.origin))
        if not (dest / "py").is_dir():
            raise BuildError(f"{self.origin} did not unpack to a MicroPython tree (no py/ in {dest})")
        return dest

    @property
    def commit(self) -> str:
        name = self.origin.name
        if name.startswith("micropython-") and name.endswith("-src.tar.gz"):
            return name[len("micropython-"): -len("-src.tar.gz")]
        try:
            return subprocess.run(["git", "-C", str(self.origin), "rev-parse", "--short", "HEAD"],
                                  capture_output=True, text=True, timeout=10).stdout.strip() or "unknown"
        except OSError:
            return "unknown"

    # ------------------------------------------------------------------ make
    def _make(self, name: str, cwd: Path, args: list[str], product: Path, always: bool) -> Path:
        """Run make (under the cache lock) unless `product` exists and `always` is False."""
        log = self.cache / "logs" / f"{name}.log"
        log.parent.mkdir(parents=True, exist_ok=True)
        with _locked(self.cache / ".lock"):
            if product.is_file() and not always:
                return product
            if shutil.which("make") is None:
                raise BuildError("`make` is not on PATH (needed to build MicroPython)")
            full = not product.is_file()
            jobs = str(min(2, os.cpu_count() or 1))
            cmd = ["make", "-C", str(cwd), "-j", jobs, *args]
            t0 = time.perf_counter()
            with open(log, "w") as f:
                f.write("$ " + " ".join(cmd) + "\n")
                f.flush()
                r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT, timeout=1800)
            dt = time.perf_counter() - t0
            if r.returncode != 0 or not product.is_file():
                tail = "\n".join(log.read_text(errors="replace").splitlines()[-30:])
                raise BuildError(f"building {name} failed (exit {r.returncode}); log {log}:\n{tail}")
            self.build_seconds[name] = round(dt, 1)
            self._record_time(name if full else name + " (incremental)", dt)
            return product

    def _record_time(self, name: str, dt: float) -> None:
        f = self.cache / "build-times.json"
        try:
            d = json.loads(f.read_text()) if f.is_file() else {}
        except ValueError:
            d = {}
        d[name] = round(dt, 1)
        f.write_text(json.dumps(d, indent=1))

    def recorded_build_seconds(self) -> dict[str, float]:
        """Seconds of the last build of each target, as recorded in the cache (a first, full
        build under its name; the last incremental one under "<name> (incremental)")."""
        f = self.cache / "build-times.json"
        try:
            return json.loads(f.read_text()) if f.is_file() else {}
        except ValueError:
            return {}

    # ------------------------------------------------------------------ targets
    def mpy_cross(self) -> Path:
        build = self.cache / "build-mpy-cross"
        return self._make("mpy-cross", self.src / "mpy-cross", [f"BUILD={build}"], build / "mpy-cross",
                          always=self.origin.is_dir())

    def unix(self) -> Path:
        """The unix port (x86-64: native and viper emitters)."""
        if shutil.which("gcc") is None and shutil.which("cc") is None:
            raise BuildError("no C compiler (gcc) on PATH: needed to build the MicroPython unix port")
        build = self.cache / "build-unix"
        return self._make("unix", self.src / "ports" / "unix", [*UNIX_MAKE_ARGS, f"BUILD={build}"],
                          build / "micropython", always=self.origin.is_dir())

    def qemu(self, board: str, manifest: Path) -> Path:
        """The bare-metal qemu port for `board` with `manifest` frozen; returns firmware.elf.

        make always runs (it is incremental, a few seconds): the frozen firmware changes with
        the repo. The build folder is per board."""
        info = QEMU_BOARDS[board]
        if shutil.which("arm-none-eabi-gcc") is None:
            raise ToolMissing("arm-none-eabi-gcc is not on PATH: apt-get install gcc-arm-none-eabi "
                              "libnewlib-arm-none-eabi")
        mpy_cross = self.mpy_cross()
        build = self.cache / f"build-qemu-{board}"
        # MPY_LIB_DIR must name a folder holding a README.md (micropython-lib is not needed)
        libdir = self.cache / "no-micropython-lib"
        libdir.mkdir(exist_ok=True)
        (libdir / "README.md").write_text("empty stand-in for micropython-lib: nothing is required from it\n")
        args = [f"BOARD={board}", f"BUILD={build}", f"FROZEN_MANIFEST={manifest}", f"MPY_LIB_DIR={libdir}",
                f"MICROPY_MPYCROSS={mpy_cross}", f"MICROPY_MPYCROSS_DEPENDENCY={mpy_cross}"]
        if info["board_dir"] is not None:
            args.append(f"BOARD_DIR={info['board_dir']}")
        return self._make(f"qemu-{board}", self.src / "ports" / "qemu", args, build / "firmware.elf",
                          always=True)


class ToolMissing(Exception):
    """A system tool (cross compiler, qemu) is missing though the source is there."""


def firmware_digest() -> str:
    """Hash of every firmware source file (what a frozen build depends on)."""
    h = hashlib.sha256()
    for p in sorted(FIRMWARE.rglob("*.py")):
        if "__pycache__" in p.parts:
            continue
        h.update(str(p.relative_to(FIRMWARE)).encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:12]


# ---------------------------------------------------------------------- qemu + raw REPL
class QemuError(Exception):
    """qemu died, timed out, or the raw REPL did not answer as expected."""


class RawRepl:
    """A qemu-system-arm running a MicroPython firmware.elf, driven over its raw REPL on
    stdin/stdout as mpremote does (Ctrl-C, Ctrl-A, code, Ctrl-D; read "OK", stdout, 0x04,
    stderr, 0x04, ">"). `icount=True` adds -icount shift=0: 1 ns of virtual time per guest
    instruction, so time.ticks_us() counts thousands of instructions."""

    def __init__(self, elf: Path, machine: str, icount: bool = True, timeout: float = 600.0):
        qemu = shutil.which("qemu-system-arm")
        if qemu is None:
            raise ToolMissing("qemu-system-arm is not on PATH: apt-get install qemu-system-arm")
        self.cmd = [qemu, "-machine", machine, "-nographic", "-monitor", "null", "-semihosting",
                    "-serial", "stdio", *(["-icount", "shift=0"] if icount else []), "-kernel", str(elf)]
        self.timeout = timeout
        self.p = subprocess.Popen(self.cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, bufsize=0)
        self.buf = b""
        self.banner = b""
        try:
            self.p.stdin.write(b"\r\x03\x03")
            self.banner = self._until(b">>> ", 60)
            self.p.stdin.write(b"\x01")
            self._until(b"raw REPL; CTRL-B to exit\r\n>", 60)
        except BaseException:
            self.close()
            raise

    def _until(self, token: bytes, timeout: float) -> bytes:
        import select

        t_end = time.monotonic() + timeout
        fd = self.p.stdout.fileno()
        while token not in self.buf:
            left = t_end - time.monotonic()
            if left <= 0:
                raise QemuError(f"timed out after {timeout:.0f} s waiting for {token!r}; "
                                f"got {self.buf[-400:]!r}")
            r, _, _ = select.select([fd], [], [], min(left, 1.0))
            if r:
                d = os.read(fd, 65536)
                if not d:
                    err = self.p.stderr.read().decode(errors="replace") if self.p.poll() is not None else ""
                    raise QemuError(f"qemu exited (rc {self.p.poll()}) waiting for {token!r}: {err.strip()} "
                                    f"{self.buf[-400:]!r}")
                self.buf += d
        i = self.buf.index(token) + len(token)
        out, self.buf = self.buf[:i], self.buf[i:]
        return out

    def exec(self, code: str, timeout: float | None = None) -> tuple[str, str]:
        """Run `code`; returns (stdout, stderr) of the Python (stderr holds a traceback)."""
        timeout = timeout or self.timeout
        self.p.stdin.write(code.encode() + b"\x04")
        ok = self._until(b"OK", 30)
        if not ok.endswith(b"OK"):
            raise QemuError(f"raw REPL did not accept the code: {ok!r}")
        out = self._until(b"\x04", timeout)[:-1]
        err = self._until(b"\x04", 30)[:-1]
        self._until(b">", 30)
        return (out.decode(errors="replace").replace("\r\n", "\n"),
                err.decode(errors="replace").replace("\r\n", "\n"))

    def close(self) -> None:
        if self.p.poll() is None:
            self.p.kill()
        self.p.wait(timeout=10)
        for s in (self.p.stdin, self.p.stdout, self.p.stderr):
            if s:
                s.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def parse_results(stdout: str) -> dict:
    """The tick harness's "R key int" lines as a dict; "W ..." lines under "warnings"."""
    out: dict = {"warnings": []}
    for line in stdout.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0] == "R":
            out[parts[1]] = int(parts[2])
        elif line.startswith("W "):
            out["warnings"].append(line[2:])
        elif line.startswith("PARTNAMES "):
            out["part_names"] = line.split(" ", 1)[1].split(",")
    out["done"] = "DONE" in stdout.splitlines()
    return out


def run_tick_harness(elf: Path, machine: str, n_ticks: int = 400, heap_ticks: int = 1100,
                     split_ticks: int = 400, valve: str = "servo", soft: bool = False,
                     timeout: float = 900.0) -> dict:
    """benchmarks/qemu/tick_harness.py on one qemu build; returns parse_results() plus
    "stderr" (a traceback, if any) and "banner". `soft`: every set-point carries a soft
    direction (the harness's SOFT)."""
    harness = (QEMU_DATA / "tick_harness.py").read_text()
    head = (f"N_TICKS = {int(n_ticks)}\nHEAP_TICKS = {int(heap_ticks)}\nSPLIT_TICKS = {int(split_ticks)}\n"
            f"VALVE = {valve!r}\nSOFT = {1 if soft else 0}\n")
    with RawRepl(elf, machine) as repl:
        out, err = repl.exec(head + harness, timeout=timeout)
        res = parse_results(out)
        res["stderr"] = err
        res["stdout"] = out
        res["banner"] = repl.banner.decode(errors="replace").strip().splitlines()[0]
    return res
