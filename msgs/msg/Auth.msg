# Authentication of one hmr message (hmr_runtime.auth): an HMAC-SHA256, keyed by the run's secret,
# over the topic name and the whole serialized message with these 32 bytes zeroed; and the
# publisher's sequence number on that topic (1, 2, ...), so a replayed message is refused.
# It is the first field of every hmr_msgs message that goes on a topic, so its place in the CDR
# is fixed (bytes 4..36 and 36..44 after the encapsulation header): receivers check it before
# deserializing. Zero when the run is not authenticated.
uint8[32] mac
uint64 seq
