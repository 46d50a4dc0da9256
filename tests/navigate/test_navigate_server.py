#!/usr/bin/python3
"""endoproto-navigate's server under bad clients (python3-websocket and raw sockets, 127.0.0.1
only, bounded in count and time): oversized, malformed, out-of-range and binary messages and a
flood each close the offending connection with WebSocket code 1008 (policy) and a reason, abrupt
disconnects and broken HTTP requests are shrugged off, and meanwhile a well-behaved controlling
client keeps receiving frames and states and its commands keep applying; a newcomer is served
after it all, and SIGINT ends the program with exit 0.

  test_navigate_server.py --bin DIR --work DIR
"""
import argparse
import json
import os
import socket
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import navigate_harness as h  # noqa: E402

check = h.Checks()


class GoodClient(threading.Thread):
    """The controller: reads everything, counts frames and keeps the latest state."""

    def __init__(self, url):
        super().__init__(daemon=True)
        self.ws = h.ws_connect(url)
        self.frames = 0
        self.state = None
        self.role = None
        self.error = None
        self.running = True
        self.start()

    def run(self):
        import websocket
        try:
            while self.running:
                op, data = self.ws.recv_data()
                if op == websocket.ABNF.OPCODE_BINARY:
                    f = h.frame_header(data)
                    self.frames += 1
                    self.ws.send(json.dumps({"type": "ack", "frame": f["frame"]}, separators=(",", ":")))
                elif op == websocket.ABNF.OPCODE_TEXT:
                    m = json.loads(data)
                    if m["type"] == "state":
                        self.state = m
                    elif m["type"] == "role":
                        self.role = m["role"]
                elif op == websocket.ABNF.OPCODE_CLOSE:
                    self.error = "closed by the server"
                    return
        except Exception as e:  # noqa: BLE001 - any end of the stream is a failure of the test
            if self.running:
                self.error = repr(e)

    def frames_in(self, seconds):
        n0 = self.frames
        time.sleep(seconds)
        return (self.frames - n0) / seconds


def close_code_after(url, send):
    """Connects, lets send(ws) misbehave, then returns the close code and reason the server sent
    (None when the connection ended without a close frame) within 5 s."""
    import websocket
    ws = h.ws_connect(url)
    try:
        send(ws)
        t0 = time.time()
        while time.time() - t0 < 5:
            op, data = ws.recv_data(control_frame=True)
            if op == websocket.ABNF.OPCODE_CLOSE:
                code = int.from_bytes(data[:2], "big") if len(data) >= 2 else None
                return code, data[2:].decode(errors="replace")
    except (websocket.WebSocketConnectionClosedException, ConnectionError, OSError):
        return None, "connection ended"
    finally:
        ws.close()
    return None, "still open after 5 s"


def flood(ws):
    for i in range(300):
        ws.send(json.dumps({"type": "pause", "seq": i + 1}))


def raw(port, payload, half_close=False):
    """Sends payload on a plain TCP connection and drops it (the server may drop it first)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=5)
    try:
        s.sendall(payload)
        if half_close:
            s.shutdown(socket.SHUT_WR)
    except OSError:
        pass
    s.close()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    args = ap.parse_args()
    os.makedirs(args.work, exist_ok=True)
    inputs = h.make_inputs(args.bin, args.work)
    nav = h.Navigator(args.bin, inputs)
    try:
        good = GoodClient(nav.ws_url)
        time.sleep(1.0)
        check(good.role == "control", f"the first client controls (role {good.role})")
        rate0 = good.frames_in(1.0)
        check(rate0 > 5, f"the controller receives frames ({rate0:.0f}/s)")

        cases = [
            ("an oversized message (5000 bytes)", lambda ws: ws.send(json.dumps({"type": "pause", "pad": "x" * 5000}))),
            ("malformed JSON", lambda ws: ws.send('{"type": "push", "speed_mm_s": ')),
            ("an out-of-range speed", lambda ws: ws.send(json.dumps({"type": "push", "speed_mm_s": 1e6}))),
            ("a non-finite bend", lambda ws: ws.send('{"type": "bend", "x": NaN, "y": 0}')),
            ("an unknown type", lambda ws: ws.send(json.dumps({"type": "teleport"}))),
            ("an unknown key", lambda ws: ws.send(json.dumps({"type": "pause", "now": True}))),
            ("a binary message", lambda ws: ws.send_binary(b"\x00\x01\x02")),
            ("an ack of a frame never sent", lambda ws: ws.send('{"type":"ack","frame":4000000000}')),
            ("a flood of 300 messages", flood),
        ]
        for what, send in cases:
            code, reason = close_code_after(nav.ws_url, send)
            if what.startswith("an oversized"):
                # The server stops reading at the bound and closes (1009, too big, from Beast); the
                # client, still sending, may see the connection reset before the close frame.
                check(code in (1008, 1009) or reason == "connection ended",
                      f"{what} closes its connection: got {code} ({reason})")
            else:
                check(code == 1008, f"{what} closes its connection with 1008: got {code} ({reason})")

        # Abrupt ends: a WebSocket dropped without a close frame, one dropped in the middle of a
        # frame, a half-sent HTTP request, an oversized HTTP header, garbage.
        ws = h.ws_connect(nav.ws_url)
        ws.sock.close()
        ws = h.ws_connect(nav.ws_url)
        ws.sock.sendall(b"\x81\xfe\x10\x00abcd")  # a masked text frame announcing 4096 bytes, then gone
        ws.sock.close()
        raw(nav.port, b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\n")
        raw(nav.port, b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Long: " + b"a" * 20000 + b"\r\n\r\n", half_close=True)
        raw(nav.port, os.urandom(4096), half_close=True)

        check(nav.alive(), "the server is still running")
        check(good.error is None, f"the controller's connection survived it all ({good.error})")
        rate1 = good.frames_in(1.5)
        check(rate1 > 5, f"the controller still receives frames ({rate1:.0f}/s)")

        # The controller's commands still apply: a push moves the chain (4 mm/s for 1 s: 4 mm,
        # at least 2 mm allowing for the ramp and the timing of this client).
        d0 = good.state["insertion_mm"]
        good.ws.send(json.dumps({"type": "push", "speed_mm_s": 4, "seq": 7}))
        time.sleep(1.0)
        good.ws.send(json.dumps({"type": "push", "speed_mm_s": 0, "seq": 8}))
        time.sleep(0.3)
        d1 = good.state["insertion_mm"]
        check(d1 - d0 >= 2.0 and good.state["last_seq"] == 8,
              f"the controller's push applies: depth {d0:.2f} -> {d1:.2f} mm, last_seq {good.state['last_seq']}")

        # A client that acknowledges no frame gets two, then none until it does (none queue up).
        import websocket
        lazy = h.ws_connect(nav.ws_url)
        t0, lazy_frames = time.time(), 0
        lazy.settimeout(0.2)
        while time.time() - t0 < 1.5:
            try:
                op, data = lazy.recv_data()
                lazy_frames += op == websocket.ABNF.OPCODE_BINARY
            except websocket.WebSocketTimeoutException:
                pass
        lazy.close()
        check(lazy_frames == 2, f"a client that acknowledges nothing gets 2 frames in 1.5 s (got {lazy_frames})")

        # A newcomer watches; when the controller leaves it takes over.
        newcomer = GoodClient(nav.ws_url)
        time.sleep(0.5)
        check(newcomer.role == "watch", f"a second client watches (role {newcomer.role})")
        good.running = False
        good.ws.close()
        time.sleep(0.5)
        check(newcomer.role == "control", f"when the controller leaves, the watcher controls (role {newcomer.role})")
        check(newcomer.frames_in(1.0) > 5, "the new controller receives frames")
        newcomer.running = False
        newcomer.ws.close()
    finally:
        rc = nav.stop()
    check(rc == 0, f"SIGINT ends the program with exit 0 (got {rc}): {nav.stderr.strip()[-300:]}")
    check.finish("endoproto-navigate's server survived every bad client")


if __name__ == "__main__":
    main()
