"""Strand file formats: OBJ polylines, USC-HairSalon ``.data`` and cyHair ``.hair``."""

from hairsketch.strands.formats.common import StrandFileError, StrandFileNotFoundError
from hairsketch.strands.formats.cyhair import decode_hair, encode_hair, read_hair, write_hair
from hairsketch.strands.formats.obj import decode_obj, encode_obj, read_obj, write_obj
from hairsketch.strands.formats.usc_data import decode_data, encode_data, read_data, write_data

__all__ = [
    "StrandFileError",
    "StrandFileNotFoundError",
    "decode_data",
    "encode_data",
    "read_data",
    "write_data",
    "decode_hair",
    "encode_hair",
    "read_hair",
    "write_hair",
    "decode_obj",
    "encode_obj",
    "read_obj",
    "write_obj",
]
