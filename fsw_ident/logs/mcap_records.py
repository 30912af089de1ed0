"""The MCAP format as the reader and the writer of :mod:`fsw_ident.logs` lay it out: the magic,
the records' opcodes and the sizes of the fixed records.

May import: nothing of the package.
"""

MAGIC = b"\x89MCAP0\r\n"
_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _MESSAGE_INDEX, _CHUNK_INDEX = range(1, 9)
_DATA_END = 0x0F
_FOOTER_RECORD = 1 + 8 + 20
_MESSAGE_HEADER = 1 + 8 + 2 + 4 + 8 + 8   # opcode, length, channel, sequence, log and publish time
_LOG_TIME = 1 + 8 + 2 + 4                 # where the log time sits in a message record
