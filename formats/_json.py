"""Reading a JSON document a user names (a glTF's JSON, a bone map): one FormatError, never a
RecursionError or a codec error without the file's name.

orjson parses it, as the stream codec does (``formats.stream.codec``): it refuses a document
nested deeper than ``MAX_JSON_DEPTH`` (1024) levels before building anything, where the
standard library's ``json`` recurses until it raises ``RecursionError``. JSON is UTF-8; a
byte order mark is skipped (the glTF specification lets readers ignore one).
"""

from __future__ import annotations

import orjson

from formats.errors import FormatError
from formats.stream.codec import MAX_JSON_DEPTH

BOM = b"\xef\xbb\xbf"


def loads(data: bytes, where: str, what: str = "JSON") -> object:
    """The JSON value in ``data`` (bytes); a FormatError naming ``where`` (and the line) when the
    bytes are not UTF-8, not JSON, or nested more than ``MAX_JSON_DEPTH`` levels deep. ``what``
    names the document in the message (``"glTF JSON"``, ``"a JSON bone map"``)."""
    data = bytes(data)
    if data.startswith(BOM):
        data = data[len(BOM):]
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        raise FormatError(f"not {what}: not UTF-8 (byte {e.start})", where, line) from None
    try:
        return orjson.loads(data)
    except orjson.JSONDecodeError as e:
        if "depth limit" in e.msg or "recursion" in e.msg.lower():
            raise FormatError(f"not {what}: nested more than {MAX_JSON_DEPTH} levels deep", where, e.lineno) \
                from None
        raise FormatError(f"not {what}: {e.msg[:80]}", where, e.lineno) from None
