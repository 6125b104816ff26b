"""`sonomap view`: the static file server behind the web viewer, over raw sockets.

Runs without a browser, node or a built viewer: a fake viewer folder and a fake map folder are
made in a temporary directory. Checks the printed URL, MIME types, bodies, HEAD, 403 on path
traversal (plain, percent-encoded, through a symlink), the virtual /map-files.json (which of the
viewer's files the map folder has; simulation.json appears when written), 404, 405, 400, a
browser-style idle
preconnect that must not block other requests, stopping on SIGTERM and SIGINT, and the errors
for a map folder without map.glb / acoustics.json or an unbuilt viewer.

Usage: python3 test_view_server.py  (environment: SONOMAP_BIN = the sonomap binary)
"""

import json
import os
import signal
import socket
import subprocess
import tempfile
import time
import unittest
from pathlib import Path

SONOMAP = os.environ.get("SONOMAP_BIN", "sonomap")


def request(port, raw, timeout=10.0):
    """Sends raw request bytes; returns (status, headers dict, body bytes)."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as s:
        s.sendall(raw)
        data = b""
        while True:
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    status = int(lines[0].split(" ")[1])
    headers = {}
    for line in lines[1:]:
        key, _, value = line.partition(":")
        headers[key.strip().lower()] = value.strip()
    return status, headers, body


def get(port, target, method="GET"):
    return request(port, f"{method} {target} HTTP/1.1\r\nHost: localhost\r\n\r\n".encode())


class ViewServerTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        root = Path(cls.tmp.name)
        cls.web = root / "dist"
        (cls.web / "assets").mkdir(parents=True)
        (cls.web / "index.html").write_text("<!doctype html><title>viewer</title>")
        (cls.web / "assets" / "app.js").write_text("console.log('sonomap');")
        (cls.web / "assets" / "app.css").write_text("body{}")
        (cls.web / "logo.png").write_bytes(b"\x89PNG\r\n\x1a\n")
        cls.map = root / "my map"
        cls.map.mkdir()
        cls.glb = bytes(range(256)) * 4096  # 1 MiB, binary
        (cls.map / "map.glb").write_bytes(cls.glb)
        (cls.map / "acoustics.json").write_text('{"rt60_sabine_s": [1.0]}')
        (cls.map / "map.ply").write_bytes(b"ply\n")
        (root / "secret.txt").write_text("outside")
        (cls.map / "escape.txt").symlink_to(root / "secret.txt")
        cls.server = subprocess.Popen(
            [SONOMAP, "view", str(cls.map), "--port", "0", "--web-dir", str(cls.web)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        cls.url = cls.server.stdout.readline().strip()
        assert cls.url.startswith("http://127.0.0.1:"), cls.url
        cls.port = int(cls.url.rsplit(":", 1)[1].rstrip("/"))

    @classmethod
    def tearDownClass(cls):
        if cls.server.poll() is None:
            cls.server.kill()
            cls.server.wait()
        cls.server.stdout.close()
        cls.server.stderr.close()
        cls.tmp.cleanup()

    def test_url_line(self):
        self.assertRegex(self.url, r"^http://127\.0\.0\.1:\d+/$")
        self.assertNotEqual(self.port, 0)

    def test_files_and_mime_types(self):
        cases = {
            "/": ("text/html", b"<!doctype html><title>viewer</title>"),
            "/index.html": ("text/html", None),
            "/assets/app.js": ("text/javascript", b"console.log('sonomap');"),
            "/assets/app.css": ("text/css", None),
            "/logo.png": ("image/png", None),
            "/map/map.glb": ("model/gltf-binary", self.glb),
            "/map/acoustics.json": ("application/json", None),
            "/map/map.ply": ("application/octet-stream", None),
            "/map/acoustics.json?v=3": ("application/json", None),
        }
        for target, (mime, body) in cases.items():
            with self.subTest(target=target):
                status, headers, data = get(self.port, target)
                self.assertEqual(status, 200)
                self.assertTrue(headers["content-type"].startswith(mime), headers["content-type"])
                self.assertEqual(int(headers["content-length"]), len(data))
                if body is not None:
                    self.assertEqual(data, body)

    def test_head_has_length_but_no_body(self):
        status, headers, data = get(self.port, "/map/map.glb", method="HEAD")
        self.assertEqual(status, 200)
        self.assertEqual(int(headers["content-length"]), len(self.glb))
        self.assertEqual(data, b"")

    def test_path_traversal_is_forbidden(self):
        for target in [
            "/../secret.txt",
            "/map/../../secret.txt",
            "/map/%2e%2e/secret.txt",
            "/map/..%2fsecret.txt",
            "/%2E%2E/%2E%2E/etc/passwd",
            "/map/escape.txt",  # a symlink out of the map folder
            "/map/a%00b",
            "/map/..\\secret.txt",
            "/map/%zz",
            "relative/path",
        ]:
            with self.subTest(target=target):
                status, _, data = get(self.port, target)
                self.assertEqual(status, 403)
                self.assertNotIn(b"outside", data)

    def test_map_files(self):
        def listed():
            status, headers, body = get(self.port, "/map-files.json")
            self.assertEqual(status, 200)
            self.assertTrue(headers["content-type"].startswith("application/json"))
            return json.loads(body)["files"]

        self.assertEqual(listed(), ["map.glb", "acoustics.json"])
        self.assertEqual(get(self.port, "/map/simulation.json")[0], 404)
        sim = self.map / "simulation.json"
        try:
            # A symlink out of the map folder is neither listed nor served.
            sim.symlink_to(Path(self.tmp.name) / "secret.txt")
            self.assertEqual(listed(), ["map.glb", "acoustics.json"])
            self.assertEqual(get(self.port, "/map/simulation.json")[0], 403)
            sim.unlink()
            sim.write_text('{"pairs": []}')
            self.assertEqual(listed(), ["map.glb", "acoustics.json", "simulation.json"])
            status, headers, body = get(self.port, "/map/simulation.json")
            self.assertEqual(status, 200)
            self.assertTrue(headers["content-type"].startswith("application/json"))
            self.assertEqual(body, b'{"pairs": []}')
            status, headers, body = get(self.port, "/map-files.json", method="HEAD")
            self.assertEqual((status, body), (200, b""))
            self.assertGreater(int(headers["content-length"]), 0)
        finally:
            sim.unlink(missing_ok=True)

    def test_not_found(self):
        for target in ["/nope.js", "/map/nope.glb", "/map/", "/assets/"]:
            with self.subTest(target=target):
                self.assertEqual(get(self.port, target)[0], 404)

    def test_methods_and_malformed_requests(self):
        self.assertEqual(get(self.port, "/", method="POST")[0], 405)
        self.assertEqual(request(self.port, b"GARBAGE\r\n\r\n")[0], 400)
        self.assertEqual(request(self.port, b"GET / HTTP/9.9\r\n\r\n")[0], 400)
        huge = b"GET / HTTP/1.1\r\nX-Long: " + b"a" * 20000 + b"\r\n\r\n"
        self.assertEqual(request(self.port, huge)[0], 431)

    def test_idle_connection_does_not_block(self):
        # Browsers open speculative connections that never send a request.
        idle = socket.create_connection(("127.0.0.1", self.port))
        try:
            start = time.monotonic()
            self.assertEqual(get(self.port, "/map/acoustics.json")[0], 200)
            self.assertLess(time.monotonic() - start, 2.0)
        finally:
            idle.close()

    def test_recovers_from_descriptor_exhaustion(self):
        # A server limited to 40 descriptors, 60 idle connections: it must neither spin nor stop
        # answering once they close (it used to loop at 100 % CPU, answering nothing).
        import resource

        # Under AddressSanitizer the runtime takes descriptors and address space of its own, so a
        # 40-descriptor limit measures ASan, not the server; the normal build runs this test.
        linked = subprocess.run(["ldd", SONOMAP], capture_output=True, text=True).stdout
        if "libasan" in linked or "libtsan" in linked:
            self.skipTest("descriptor limits are not meaningful under a sanitizer runtime")

        def limit():
            resource.setrlimit(resource.RLIMIT_NOFILE, (40, 40))

        server = subprocess.Popen(
            [SONOMAP, "view", str(self.map), "--port", "0", "--web-dir", str(self.web)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=limit)
        try:
            port = int(server.stdout.readline().strip().rsplit(":", 1)[1].rstrip("/"))
            idle = []
            for _ in range(60):
                try:
                    idle.append(socket.create_connection(("127.0.0.1", port), timeout=2))
                except OSError:
                    break
            time.sleep(0.3)

            def cpu_s():
                fields = Path(f"/proc/{server.pid}/stat").read_text().rsplit(")", 1)[1].split()
                return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

            before = cpu_s()
            time.sleep(1.0)
            self.assertLess(cpu_s() - before, 0.3, "the server spins while out of descriptors")
            for s in idle:
                s.close()
            deadline = time.monotonic() + 5
            status = None
            while time.monotonic() < deadline and status != 200:
                try:
                    status = get(port, "/map/acoustics.json")[0]
                except (OSError, IndexError):  # refused, or closed unanswered while still full
                    time.sleep(0.1)
            self.assertEqual(status, 200, "no answer after the idle connections closed")
        finally:
            server.send_signal(signal.SIGTERM)
            server.wait(timeout=10)
            server.stdout.close()
            server.stderr.close()

    def test_zz_stops_on_sigterm(self):  # last: stops the shared server
        self.server.send_signal(signal.SIGTERM)
        self.assertEqual(self.server.wait(timeout=5), 0)
        self.assertIn("stopped", self.server.stderr.read())


def run_view(*args):
    return subprocess.run([SONOMAP, "view", *args], capture_output=True, text=True, timeout=10)


class ViewServerErrorsTest(unittest.TestCase):
    def test_missing_map_files(self):
        with tempfile.TemporaryDirectory() as tmp:
            web = Path(tmp) / "dist"
            web.mkdir()
            (web / "index.html").write_text("x")
            map_dir = Path(tmp) / "map"
            map_dir.mkdir()
            r = run_view(str(map_dir), "--web-dir", str(web))
            self.assertEqual(r.returncode, 1)
            self.assertIn("no map.glb", r.stderr)
            self.assertIn(str(map_dir), r.stderr)
            self.assertIn("sonomap acoustics", r.stderr)
            (map_dir / "map.glb").write_bytes(b"glTF")
            r = run_view(str(map_dir), "--web-dir", str(web))
            self.assertEqual(r.returncode, 1)
            self.assertIn("no acoustics.json", r.stderr)
            r = run_view(str(Path(tmp) / "absent"), "--web-dir", str(web))
            self.assertEqual(r.returncode, 1)
            self.assertIn("not a directory", r.stderr)

    def test_viewer_not_built(self):
        with tempfile.TemporaryDirectory() as tmp:
            map_dir = Path(tmp)
            (map_dir / "map.glb").write_bytes(b"glTF")
            (map_dir / "acoustics.json").write_text("{}")
            r = run_view(str(map_dir), "--web-dir", str(map_dir / "no-dist"))
            self.assertEqual(r.returncode, 1)
            self.assertIn("not built", r.stderr)
            self.assertIn("npm run build", r.stderr)
            env = dict(os.environ, SONOMAP_WEB_DIR=str(map_dir / "env-dist"))
            r = subprocess.run([SONOMAP, "view", str(map_dir)], capture_output=True, text=True,
                               timeout=10, env=env)
            self.assertEqual(r.returncode, 1)
            self.assertIn("env-dist", r.stderr)

    def test_bad_port_and_host(self):
        with tempfile.TemporaryDirectory() as tmp:
            root = Path(tmp)
            (root / "web").mkdir()
            (root / "web" / "index.html").write_text("x")
            (root / "map.glb").write_bytes(b"glTF")
            (root / "acoustics.json").write_text("{}")
            web = ["--web-dir", str(root / "web")]
            r = run_view(tmp, "--port", "70000", *web)
            self.assertEqual(r.returncode, 1)
            self.assertIn("--port", r.stderr)
            r = run_view(tmp, "--host", "not-an-ip", *web)
            self.assertEqual(r.returncode, 1)
            self.assertIn("not an IPv4 address", r.stderr)
            with socket.socket() as busy:
                busy.bind(("127.0.0.1", 0))
                busy.listen()
                port = busy.getsockname()[1]
                r = run_view(tmp, "--port", str(port), "--host", "localhost", *web)
                self.assertEqual(r.returncode, 1)
                self.assertIn(f"127.0.0.1:{port}: cannot listen", r.stderr)
                self.assertIn("--port 0", r.stderr)

    def test_sigint_stops(self):
        with tempfile.TemporaryDirectory() as tmp:
            root = Path(tmp)
            (root / "web").mkdir()
            (root / "web" / "index.html").write_text("x")
            (root / "map.glb").write_bytes(b"glTF")
            (root / "acoustics.json").write_text("{}")
            p = subprocess.Popen([SONOMAP, "view", tmp, "--port", "0", "--web-dir",
                                  str(root / "web")], stdout=subprocess.PIPE,
                                 stderr=subprocess.DEVNULL, text=True)
            port = int(p.stdout.readline().strip().rsplit(":", 1)[1].rstrip("/"))
            self.assertEqual(get(port, "/")[0], 200)
            p.send_signal(signal.SIGINT)
            self.assertEqual(p.wait(timeout=5), 0)
            p.stdout.close()


if __name__ == "__main__":
    unittest.main(verbosity=2)
