"""Foxglove's protobuf messages decoded from the schema a file carries (its FileDescriptorSet).

The schema travels in the file, so a reader needs no copy of Foxglove's ``.proto`` files; the
``protobuf`` package builds the message classes from it, once per schema.
"""
from __future__ import annotations

from functools import lru_cache

from google.protobuf import descriptor_pb2, descriptor_pool, json_format, message_factory


@lru_cache(maxsize=64)
def _message_class(name: str, descriptor_set: bytes):
    fds = descriptor_pb2.FileDescriptorSet.FromString(descriptor_set)
    pool = descriptor_pool.DescriptorPool()
    for fd in fds.file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def parse_protobuf(name: str, descriptor_set: bytes, data: bytes):
    """The message; raises ``google.protobuf.message.DecodeError`` when ``data`` is not one."""
    cls = _message_class(name, bytes(descriptor_set))
    msg = cls()
    msg.ParseFromString(data)
    return msg


def decode_protobuf(name: str, descriptor_set: bytes, data: bytes) -> dict:
    return json_format.MessageToDict(parse_protobuf(name, descriptor_set, data), preserving_proto_field_name=True)
