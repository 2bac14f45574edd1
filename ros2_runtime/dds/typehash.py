"""RIHS01 type hashes for endpoint USER_DATA (``typehash=RIHS01_<64 hex>;``), as rmw puts
them there. Graph information only (nothing compares them); computed with rosbags' Jazzy
typestore, an independent implementation of rosidl's type-description hash."""

import functools

__all__ = ["type_hash", "user_data_for"]


@functools.lru_cache(maxsize=None)
def type_hash(ros_type: str) -> str | None:
    try:
        from rosbags.typesys import Stores, get_typestore

        return get_typestore(Stores.ROS2_JAZZY).hash_rihs01(ros_type)
    except Exception:  # unknown type or rosbags missing: no hash, as before Iron
        return None


def user_data_for(ros_type: str) -> bytes | None:
    digest = type_hash(ros_type)
    return f"typehash={digest};".encode() if digest else None
