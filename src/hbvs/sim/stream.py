"""A camera stream for hardware-in-the-loop runs: MJPEG over HTTP on localhost.

Each frame is rendered on demand from a pose callback (e.g. the pose of a
:class:`~hbvs.robot.epuck_sim.SimulatedEpuck`), so ``hbvs run --camera http://127.0.0.1:PORT/``
sees what a camera on the simulated robot would.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import cv2
import numpy as np


class MjpegServer:
    """Serve ``frame()`` as ``multipart/x-mixed-replace`` JPEGs at about ``fps`` frames/s.

    Parameters
    ----------
    frame : callable
        Returns the current image (grey or BGR, 8-bit).
    fps : float
        Frame rate of the stream.
    quality : int
        JPEG quality (1-100).
    """

    def __init__(
        self, frame: Callable[[], np.ndarray], fps: float = 30.0, quality: int = 95
    ) -> None:
        owner = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args: object) -> None:
                pass

            def do_GET(self) -> None:
                self.send_response(200)
                self.send_header("Content-Type", "multipart/x-mixed-replace; boundary=frame")
                self.end_headers()
                try:
                    while owner.running:
                        ok, jpg = cv2.imencode(".jpg", frame(), [cv2.IMWRITE_JPEG_QUALITY, quality])
                        if ok:
                            data = jpg.tobytes()
                            self.wfile.write(
                                b"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: "
                                + str(len(data)).encode()
                                + b"\r\n\r\n"
                                + data
                                + b"\r\n"
                            )
                        time.sleep(1.0 / fps)
                except (BrokenPipeError, ConnectionResetError):
                    pass

        self.running = True
        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.server.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/stream.mjpg"
        self._thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop serving."""
        self.running = False
        self.server.shutdown()
        self.server.server_close()

    def __enter__(self) -> MjpegServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
