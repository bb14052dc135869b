"""Open a recording in the real rerun viewer, headless, and capture what its window shows.

What a user sees at the first open of a ``.rrd`` (layout, legends, plot axes) is
decided by the viewer, not by the file, so it is checked on the viewer's window.
This module starts the viewer under a virtual X display and software Vulkan:

- ``Xvfb`` (Debian package ``xvfb``) on a free display, without the Composite
  extension: Mesa's older software Vulkan cannot draw into the 32-bit window the
  viewer asks for otherwise;
- Mesa's lavapipe Vulkan driver (package ``mesa-vulkan-drivers``), selected with
  ``VK_ICD_FILENAMES`` (the viewer's OpenGL renderer fails on this Mesa);
- a fresh viewer state folder (``XDG_DATA_HOME``), because the viewer restores the
  layout a user left for a recording over its default one: this is a first open;
- the pointer parked outside the window (a hover tooltip would cover a panel).

The window is read from the X server (``XGetImage``, libX11 through ctypes) every
:data:`POLL_SECONDS` until it stops changing, one pixel of the window per point.
The viewer's own ``--screenshot-to`` is not used: it fires ten frames after the
start, and on a loaded machine (load average 9.7, two cores) two screenshots in
three showed the loop view still empty, while the window itself showed the loops a
few seconds later without any input. Run it as::

    python -m workflows.viewer_screenshot runs/quickstart/run.rrd -o shot.png

which also prints what :mod:`workflows.screenshot_analysis` finds on it;
``--compact docs/figures/rerun_first_open.png`` writes the viewer guide's copy (256
colours). ``tests/test_rerun_viewer.py`` asserts on the same measurements; it is
skipped, with the reason, where :func:`viewer_unavailable` says the viewer cannot
start.
"""

from __future__ import annotations

import argparse
import ctypes
import ctypes.util
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["LAVAPIPE_ICD", "take_screenshot", "viewer_unavailable"]

#: Mesa's software Vulkan driver manifest on Debian/Ubuntu (x86-64).
LAVAPIPE_ICD = Path("/usr/share/vulkan/icd.d/lvp_icd.x86_64.json")
#: Window size of the screenshots [pixels]: a laptop screen.
WINDOW = (1600, 1000)
#: First display number tried for the virtual screen.
FIRST_DISPLAY = 90
#: Seconds between two reads of the window, and how many equal reads in a row settle it.
POLL_SECONDS = 1.5
SETTLED_READS = 3


def _rerun_executable() -> str | None:
    """The viewer binary of the rerun-sdk wheel (not its Python wrapper, which forks it)."""
    try:
        import rerun_cli
    except ImportError:
        return shutil.which("rerun")
    binary = Path(rerun_cli.__file__).with_name("rerun")
    return str(binary) if binary.is_file() else shutil.which("rerun")


def viewer_unavailable() -> str | None:
    """Why the viewer cannot start headless here, or None when it can.

    Returns
    -------
    str or None
        The missing piece and how to get it (``Xvfb``, the lavapipe ICD, libX11,
        the ``rerun`` command).
    """
    if sys.platform != "linux":
        return f"the headless viewer needs Linux with Xvfb (this is {sys.platform})"
    if shutil.which("Xvfb") is None:
        return "no Xvfb on PATH (Debian: apt-get install xvfb)"
    if not LAVAPIPE_ICD.is_file():
        return (
            f"no lavapipe Vulkan driver at {LAVAPIPE_ICD} "
            "(Debian: apt-get install mesa-vulkan-drivers)"
        )
    if ctypes.util.find_library("X11") is None:
        return "no libX11 (Debian: apt-get install libx11-6)"
    if _rerun_executable() is None:
        return "no rerun command (it comes with the rerun-sdk wheel)"
    return None


def _free_display() -> int:
    for number in range(FIRST_DISPLAY, FIRST_DISPLAY + 100):
        if not (
            Path(f"/tmp/.X{number}-lock").exists() or Path(f"/tmp/.X11-unix/X{number}").exists()
        ):
            return number
    raise RuntimeError(f"no free X display in :{FIRST_DISPLAY}..:{FIRST_DISPLAY + 99}")


class _XImage(ctypes.Structure):
    """The head of libX11's ``XImage`` (the fields up to the pixel layout)."""

    _fields_ = [
        ("width", ctypes.c_int),
        ("height", ctypes.c_int),
        ("xoffset", ctypes.c_int),
        ("format", ctypes.c_int),
        ("data", ctypes.c_void_p),
        ("byte_order", ctypes.c_int),
        ("bitmap_unit", ctypes.c_int),
        ("bitmap_bit_order", ctypes.c_int),
        ("bitmap_pad", ctypes.c_int),
        ("depth", ctypes.c_int),
        ("bytes_per_line", ctypes.c_int),
        ("bits_per_pixel", ctypes.c_int),
    ]


class _Display:
    """A connection to an X display through libX11 (ctypes): park the pointer, read pixels."""

    def __init__(self, name: str) -> None:
        x11 = ctypes.CDLL(ctypes.util.find_library("X11") or "libX11.so.6")
        x11.XOpenDisplay.restype = ctypes.c_void_p
        x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
        x11.XDefaultRootWindow.restype = ctypes.c_ulong
        x11.XDefaultRootWindow.argtypes = [ctypes.c_void_p]
        x11.XWarpPointer.argtypes = [
            ctypes.c_void_p,
            ctypes.c_ulong,
            ctypes.c_ulong,
            ctypes.c_int,
            ctypes.c_int,
            ctypes.c_uint,
            ctypes.c_uint,
            ctypes.c_int,
            ctypes.c_int,
        ]
        x11.XGetImage.restype = ctypes.POINTER(_XImage)
        x11.XGetImage.argtypes = [
            ctypes.c_void_p,
            ctypes.c_ulong,
            ctypes.c_int,
            ctypes.c_int,
            ctypes.c_uint,
            ctypes.c_uint,
            ctypes.c_ulong,
            ctypes.c_int,
        ]
        x11.XFree.argtypes = [ctypes.c_void_p]
        x11.XFlush.argtypes = [ctypes.c_void_p]
        x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
        self._x11 = x11
        self._connection = x11.XOpenDisplay(name.encode())
        if not self._connection:
            raise RuntimeError(f"cannot open X display {name}")
        self._root = x11.XDefaultRootWindow(self._connection)

    def park_pointer(self, x: int, y: int) -> None:
        """Move the pointer to ``(x, y)`` of the screen."""
        self._x11.XWarpPointer(self._connection, 0, self._root, 0, 0, 0, 0, x, y)
        self._x11.XFlush(self._connection)

    def read(self, width: int, height: int) -> np.ndarray:
        """The screen's top-left ``width x height`` pixels, ``(height, width, 3)`` uint8 RGB."""
        all_planes, z_pixmap = 0xFFFFFFFF, 2
        image = self._x11.XGetImage(
            self._connection, self._root, 0, 0, width, height, all_planes, z_pixmap
        )
        if not image:
            raise RuntimeError("XGetImage failed")
        try:
            head = image.contents
            if head.bits_per_pixel != 32:
                raise RuntimeError(f"expected a 32-bit screen, got {head.bits_per_pixel} bits")
            raw = ctypes.string_at(head.data, head.bytes_per_line * head.height)
        finally:
            self._x11.XFree(ctypes.cast(image, ctypes.c_void_p))  # the pixels stay the server's
        rows = np.frombuffer(raw, dtype=np.uint8).reshape(height, -1, 4)
        return np.ascontiguousarray(rows[:, :width, 2::-1])  # BGRX -> RGB

    def close(self) -> None:
        """Close the connection."""
        self._x11.XCloseDisplay(self._connection)


def _start_xvfb(number: int, width: int, height: int) -> subprocess.Popen[bytes]:
    command = [
        "Xvfb",
        f":{number}",
        "-screen",
        "0",
        f"{width}x{height}x24",
        "-nolisten",
        "tcp",
        "-extension",
        "Composite",
    ]
    server = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    socket = Path(f"/tmp/.X11-unix/X{number}")
    deadline = time.monotonic() + 20.0
    while not socket.exists():
        if server.poll() is not None or time.monotonic() > deadline:
            server.kill()
            message = server.stderr.read().decode(errors="replace") if server.stderr else ""
            raise RuntimeError(f"Xvfb :{number} did not start: {message.strip()[-500:]}")
        time.sleep(0.05)
    return server


def take_screenshot(
    recording: str | Path,
    output: str | Path,
    window: tuple[int, int] = WINDOW,
    timeout: float = 240.0,
) -> Path:
    """Open a recording in the rerun viewer under a virtual display and save its window.

    Parameters
    ----------
    recording : str or Path
        The ``.rrd`` file.
    output : str or Path
        The PNG to write (``window`` pixels).
    window : (width, height)
        Window size [pixels, one per point].
    timeout : float
        Seconds to wait for the picture to settle [s] (software rendering is slow).

    Returns
    -------
    Path
        The PNG.

    Raises
    ------
    RuntimeError
        If the viewer cannot start here (:func:`viewer_unavailable`), exits early or
        its window has not settled within ``timeout``.
    """
    from PIL import Image

    reason = viewer_unavailable()
    if reason is not None:
        raise RuntimeError(f"cannot start the rerun viewer: {reason}")
    recording, output = Path(recording).resolve(), Path(output).resolve()
    if not recording.is_file():
        raise FileNotFoundError(f"no recording at {recording}")
    width, height = window
    number = _free_display()
    server = _start_xvfb(number, width + 200, height + 200)  # room to park the pointer
    display = _Display(f":{number}")
    try:
        display.park_pointer(width + 199, height + 199)
        with tempfile.TemporaryDirectory(prefix="loopdem-viewer-") as state:
            environment = {
                **os.environ,
                "DISPLAY": f":{number}",
                "VK_ICD_FILENAMES": str(LAVAPIPE_ICD),
                "XDG_DATA_HOME": state,
                # the viewer shows its log's warnings as toasts over the plots for a
                # few seconds (Docker, software rasteriser, ...): errors only
                "RUST_LOG": "error",
            }
            command = [
                str(_rerun_executable()),
                "--renderer",
                "vulkan",
                "--bind",
                "127.0.0.1",
                "--port",
                "auto",
                "--window-size",
                f"{width}x{height}",
                str(recording),
            ]
            log = Path(state) / "viewer.log"
            with open(log, "wb") as sink:
                viewer = subprocess.Popen(
                    command, env=environment, stdout=sink, stderr=sink, start_new_session=True
                )
                try:
                    picture = _settled_picture(display, viewer, window, timeout)
                finally:
                    _stop(viewer)
            if picture is None:
                text = log.read_text(errors="replace").strip()
                raise RuntimeError(
                    f"the viewer's window did not settle within {timeout:.0f} s "
                    f"(exit code {viewer.returncode}): {text[-1500:]}"
                )
        output.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(picture).save(output)
    finally:
        display.close()
        server.terminate()
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            server.kill()
    return output


def _stop(process: subprocess.Popen[bytes]) -> None:
    """Stop a process started in its own session, and whatever it started (its group)."""
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGTERM)
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()


def _settled_picture(
    display: _Display, viewer: subprocess.Popen[bytes], window: tuple[int, int], timeout: float
) -> np.ndarray | None:
    """Read the window until :data:`SETTLED_READS` reads in a row are equal (None: never)."""
    deadline = time.monotonic() + timeout
    previous, equal = None, 0
    while time.monotonic() < deadline and viewer.poll() is None:
        time.sleep(POLL_SECONDS)
        picture = display.read(*window)
        blank = picture.max() == picture.min()  # before the window is mapped
        equal = equal + 1 if previous is not None and np.array_equal(picture, previous) else 0
        previous = picture
        if not blank and equal >= SETTLED_READS - 1:
            return picture
    return None


def main(argv: list[str] | None = None) -> int:
    """Command line: take the screenshot and print what it shows."""
    from workflows.screenshot_analysis import describe

    parser = argparse.ArgumentParser(
        prog="python -m workflows.viewer_screenshot", description=__doc__.splitlines()[0]
    )
    parser.add_argument("recording", help="RUN.rrd")
    parser.add_argument("-o", "--output", default="shot.png", help="PNG to write (shot.png)")
    parser.add_argument(
        "--window", default=f"{WINDOW[0]}x{WINDOW[1]}", help="window size in pixels (1600x1000)"
    )
    parser.add_argument(
        "--compact", metavar="PNG", help="also write a 256-colour copy (the viewer guide's figure)"
    )
    args = parser.parse_args(argv)
    width, _, height = args.window.partition("x")
    started = time.perf_counter()
    path = take_screenshot(args.recording, args.output, (int(width), int(height)))
    print(f"wrote {path} in {time.perf_counter() - started:.1f} s")
    if args.compact:
        from PIL import Image

        with Image.open(path) as image:
            image.convert("RGB").quantize(256).save(args.compact, optimize=True)
        print(f"wrote {args.compact}")
    for line in describe(path):
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
