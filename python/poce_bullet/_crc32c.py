"""CRC32C (Castagnoli) in numpy, for interpreters without the `crc32c` module.

Long inputs are cut into K equal lanes that advance together, one byte per numpy step, and
the lanes' CRCs are then joined: CRC without its pre- and post-inversion is linear over
GF(2), so crc(A || B) = shift_len(B)(crc(A)) ^ crc(B), with the shift a fixed 32x32 matrix
applied through four byte tables.
"""
import numpy as np

_POLY = 0x82F63B78  # reflected Castagnoli polynomial


def _byte_table():
    table = np.arange(256, dtype=np.uint32)
    for _ in range(8):
        table = np.where(table & 1, (table >> 1) ^ np.uint32(_POLY), table >> 1).astype(np.uint32)
    return table


_TABLE = _byte_table()
_TABLE_LIST = _TABLE.tolist()


def _advance(state, columns):
    """Runs the byte loop over rows of lane states: state[k] absorbs columns[j][k] for each j."""
    for column in columns:
        state = _TABLE[(state ^ column) & 0xFF] ^ (state >> 8)
    return state


def _shift_tables(length):
    """Byte tables of the linear map 'absorb `length` zero bytes' on a raw CRC state."""
    basis = np.left_shift(np.uint32(1), np.arange(32, dtype=np.uint32))
    images = _advance(basis, np.zeros((length, 1), dtype=np.uint32))  # image of each basis bit
    tables = []
    values = np.arange(256, dtype=np.uint32)
    for b in range(4):
        table = np.zeros(256, dtype=np.uint32)
        for bit in range(8):
            table ^= np.where((values >> bit) & 1, images[8 * b + bit], np.uint32(0)).astype(np.uint32)
        tables.append(table.tolist())
    return tables


def _raw_bytes(state, data):
    table = _TABLE_LIST
    for byte in data:
        state = table[(state ^ byte) & 0xFF] ^ (state >> 8)
    return state


def crc32c(data, value=0):
    """CRC32C of `data` (bytes-like), continuing from `value` as crc32c.crc32c does."""
    data = memoryview(data).cast("B")
    n = len(data)
    state = value ^ 0xFFFFFFFF
    if n < 8192:
        return _raw_bytes(state, data) ^ 0xFFFFFFFF
    lanes = 1 << (int(np.sqrt(n)).bit_length() - 1)
    length = n // lanes
    body = np.frombuffer(data, dtype=np.uint8, count=lanes * length).reshape(lanes, length)
    start = np.zeros(lanes, dtype=np.uint32)
    start[0] = state  # the pre-inversion enters through the first lane only: the rest is linear
    crcs = _advance(start, body.T.astype(np.uint32)).tolist()
    t0, t1, t2, t3 = _shift_tables(length)
    state = 0
    for crc in crcs:  # Horner: shift what came before past this lane, add this lane
        state = t0[state & 0xFF] ^ t1[(state >> 8) & 0xFF] ^ t2[(state >> 16) & 0xFF] ^ t3[state >> 24] ^ crc
    return _raw_bytes(state, data[lanes * length:]) ^ 0xFFFFFFFF
