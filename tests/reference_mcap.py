"""The reference the bulk MCAP writer is held to (tests) and timed against (benchmarks)."""

import numpy as np
from mcap.writer import CompressionType, Writer

from fsw_ident.logs.mcap_writer import MESSAGE_DEFINITIONS


class ReferenceWriter:
    """The same calls as :class:`LogWriter`, each message handed to the mcap package's Writer
    by itself (the way the log was written before it was laid out in bulk)."""

    def __init__(self, path, chunk_size=1 << 20, metadata=None, **options):
        """``options``: the mcap Writer's own (index types, repeated channels, chunking, ...)."""
        self.stream = open(path, "wb")
        options.setdefault("compression", CompressionType.ZSTD)
        self.writer = Writer(self.stream, chunk_size=chunk_size, **options)
        self.writer.start(profile="ros2", library="fsw-toolkit")
        if metadata:
            self.writer.add_metadata("fsw_toolkit", metadata)
        self.schemas, self.channels, self.sequence = {}, {}, {}

    def channel(self, topic, message_type, definition=None, qos=""):
        if topic not in self.channels:
            if message_type not in self.schemas:
                self.schemas[message_type] = self.writer.register_schema(
                    message_type, "ros2msg", (definition or MESSAGE_DEFINITIONS[message_type]
                                              ).encode())
            self.channels[topic] = self.writer.register_channel(
                topic, "cdr", self.schemas[message_type], {"offered_qos_profiles": qos})
            self.sequence[self.channels[topic]] = 0
        return self.channels[topic]

    def add(self, channel, time, payload):
        self.writer.add_message(channel, int(time), bytes(payload), int(time),
                                self.sequence[channel])
        self.sequence[channel] += 1

    def write(self, data):
        channel = self.channel(data.topic, data.message_type)
        for time, payload in zip(data.log_times(), data.rows()):
            self.add(channel, time, payload)

    def write_interleaved(self, topics):
        sources = [(self.channel(t.topic, t.message_type), t.rows(), t.log_times())
                   for t in topics]
        times = np.concatenate([s[2] for s in sources])
        which = np.concatenate([np.full(len(s[2]), k) for k, s in enumerate(sources)])
        row = np.concatenate([np.arange(len(s[2])) for s in sources])
        for k in np.argsort(times, kind="stable"):
            channel, rows, _ = sources[which[k]]
            self.add(channel, times[k], rows[row[k]])

    def write_serialized(self, topic, message_type, definition, times, payloads, qos=""):
        channel = self.channel(topic, message_type, definition, qos)
        for time, payload in zip(times, payloads):
            self.add(channel, time, payload)

    def close(self):
        self.writer.finish()
        self.stream.close()
