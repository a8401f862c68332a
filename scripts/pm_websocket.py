"""A minimal WebSocket client on a raw socket (RFC 6455; PROTOCOL.md 6).

Part of scripts/pm_reference.py (the entry point), written from proto/PROTOCOL.md alone.
"""

import base64
import hashlib
import json
import os
import socket
import struct
import time
import urllib.parse

from pm_format import FormatError


# WebSocket client (6, RFC 6455)

WS_GUID = b"258EAFA5-E914-47DA-95CA-C5AB0DC85B11"


class ConnectionDropped(FormatError):
    """The server closed the TCP connection without a WebSocket close frame."""


class WebSocket:
    # The server holds the answer to the upgrade until the model is ready (PROTOCOL.md 6.1):
    # building a large mesh file on first use takes tens of seconds.
    ANSWER_TIMEOUT = 600

    def __init__(self, url, timeout=30):
        u = urllib.parse.urlsplit(url)
        if u.scheme != "ws":
            raise FormatError("only ws:// URLs are supported")
        self.timeout = timeout
        self.sock = socket.create_connection((u.hostname, u.port or 80), timeout=timeout)
        self.buf = bytearray()
        self.parts, self.msg_op = [], None
        self.pings = []           # arrival times of the server's pings
        self.answer_pings = True  # False: receive pings but send no pong (a silent peer)
        self._handshake(u.netloc, u.path + ("?" + u.query if u.query else ""))

    def _handshake(self, host, target):
        key = base64.b64encode(os.urandom(16))
        request = ("GET %s HTTP/1.1\r\nHost: %s\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                   "Sec-WebSocket-Key: %s\r\nSec-WebSocket-Version: 13\r\n\r\n"
                   % (target, host, key.decode()))
        self.sock.sendall(request.encode())
        self.sock.settimeout(max(self.timeout, self.ANSWER_TIMEOUT))
        while b"\r\n\r\n" not in self.buf:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise FormatError("connection closed during the handshake")
            self.buf += chunk
        self.sock.settimeout(self.timeout)
        head, rest = bytes(self.buf).split(b"\r\n\r\n", 1)
        self.buf = bytearray(rest)
        lines = head.decode("latin-1").split("\r\n")
        status = int(lines[0].split()[1])
        headers = {k.strip().lower(): v.strip() for k, v in
                   (line.split(":", 1) for line in lines[1:] if ":" in line)}
        if status != 101:
            body = self.buf.decode(errors="replace").strip()
            raise FormatError("server refused the stream: HTTP %d %s" % (status, body))
        expected = base64.b64encode(hashlib.sha1(key + WS_GUID).digest()).decode()
        if headers.get("sec-websocket-accept") != expected:
            raise FormatError("bad Sec-WebSocket-Accept")

    def _parse_frame(self):
        """(fin, opcode, payload) of the next whole frame in the buffer, or None."""
        buf = self.buf
        if len(buf) < 2:
            return None
        b0, b1 = buf[0], buf[1]
        if b1 & 0x80:
            raise FormatError("server sent a masked frame")
        length, at = b1 & 0x7F, 2
        if length == 126:
            if len(buf) < 4:
                return None
            (length,), at = struct.unpack_from(">H", buf, 2), 4
        elif length == 127:
            if len(buf) < 10:
                return None
            (length,), at = struct.unpack_from(">Q", buf, 2), 10
        if len(buf) < at + length:
            return None
        payload = bytes(buf[at:at + length])
        del buf[:at + length]
        return b0 & 0x80, b0 & 0x0F, payload

    def next_message(self, timeout=None):
        """(opcode, payload) of the next whole message (1 text, 2 binary, 8 close), answering
        pings; None if no whole message arrived within timeout seconds (None: wait)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            frame = self._parse_frame()
            if frame is None:
                if deadline is not None:
                    left = deadline - time.monotonic()
                    if left <= 0:
                        return None
                    self.sock.settimeout(left)
                try:
                    chunk = self.sock.recv(1 << 20)
                except socket.timeout:
                    if deadline is None:
                        raise
                    return None
                except ConnectionError as e:
                    raise ConnectionDropped("connection dropped (%s)" % e)
                finally:
                    self.sock.settimeout(self.timeout)
                if not chunk:
                    raise ConnectionDropped("connection dropped")
                self.buf += chunk
                continue
            fin, opcode, payload = frame
            if opcode == 9:
                self.pings.append(time.monotonic())
                if self.answer_pings:
                    self.send(10, payload)
            elif opcode == 10:
                continue
            elif opcode == 8:
                return 8, payload
            else:
                if opcode != 0:
                    self.msg_op, self.parts = opcode, []
                self.parts.append(payload)
                if fin:
                    return self.msg_op, b"".join(self.parts)

    def send(self, opcode, payload):
        mask = os.urandom(4)
        n = len(payload)
        if n < 126:
            header = struct.pack(">BB", 0x80 | opcode, 0x80 | n)
        elif n < 65536:
            header = struct.pack(">BBH", 0x80 | opcode, 0x80 | 126, n)
        else:
            header = struct.pack(">BBQ", 0x80 | opcode, 0x80 | 127, n)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        self.sock.sendall(header + mask + masked)

    def send_json(self, msg):
        self.send(1, json.dumps(msg).encode())

    def close(self, code=1000):
        try:
            self.send(8, struct.pack(">H", code))
        except OSError:
            pass


def close_frame(payload):
    """(code, reason) of a close frame's payload (RFC 6455 5.5.1; 1005: no code)."""
    if len(payload) < 2:
        return 1005, ""
    return struct.unpack(">H", payload[:2])[0], payload[2:].decode("utf-8", errors="replace")
