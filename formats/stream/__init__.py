"""The mocapctl frame stream (``docs/stream.md``), a format like the others.

``codec`` is the one reader and writer of records (:class:`StreamReader`,
:class:`StreamWriter`, :class:`LineSource`); ``arrays`` turns batches of frames
into numpy arrays and back; ``take`` reads and writes whole takes and offers a
take in memory as a stream (:class:`TakeReader`). As a format it is
:class:`Stream` (``formats.reader.Format``), as ``formats.bvh`` is ``Bvh``.
"""

from formats.model import Header
from formats.stream.arrays import (channels_array, frame_arrays, frame_record, frame_records, frames_of,
                                   positions_array, put_frame_arrays)
from formats.stream.codec import (END_REASONS, MAX_JSON_DEPTH, MAX_LINE_BYTES, MAX_LINE_ENV, VERSION,
                                  LineSource, StreamError, StreamReader, StreamWriter,
                                  TruncatedStreamError, encode, header_from_record, header_to_record,
                                  max_line_bytes, positions_for_record)
from formats.stream.take import Stream, TakeReader, read, read_frames, read_header, take_of, write

__all__ = ["Header", "StreamReader", "StreamWriter", "LineSource", "StreamError", "TruncatedStreamError",
           "Stream", "TakeReader", "read", "read_header", "write", "read_frames", "take_of", "channels_array",
           "positions_array", "frame_arrays", "put_frame_arrays", "frame_record", "frame_records", "frames_of", "encode",
           "header_to_record", "header_from_record", "positions_for_record", "max_line_bytes",
           "VERSION", "MAX_LINE_BYTES", "MAX_LINE_ENV", "MAX_JSON_DEPTH", "END_REASONS"]
