"""Take serialized messages with their publisher's GID, through rcl's C API (a ROS adapter).

rclpy 7.1's ``take_message(..., raw=True)`` gives the message info without the publisher GID,
which the recorder needs to count losses per publisher (sequence numbers are per publisher).
rcl's ``rcl_take_serialized_message`` fills the whole ``rmw_message_info_t``; this module calls
it with ctypes on the ``rcl_subscription_t*`` of an rclpy subscription handle.

Layouts (ROS 2 Jazzy headers ``rmw/types.h``, ``rcutils/types/uint8_array.h``,
``rcutils/allocator.h``): ``rmw_message_info_t`` = {int64 source_timestamp, int64
received_timestamp, uint64 publication_sequence_number, uint64 reception_sequence_number,
rmw_gid_t publisher_gid {const char *implementation_identifier, uint8 data[16]}, bool
from_intra_process}; ``rcl_serialized_message_t`` = ``rcutils_uint8_array_t`` = {uint8
*buffer, size_t buffer_length, size_t buffer_capacity, rcutils_allocator_t allocator (four
function pointers and a state pointer)}. The layout is checked at run time: the GID's
``implementation_identifier`` of every take must point to the rmw's identifier string (read
once, then the same pointer), or the take is refused with :class:`TakeUnavailable`.

One serialized buffer is reused for every take (the middleware grows it to the largest message
seen) and freed by :meth:`SerializedTaker.close`, so taking allocates nothing per message but
the Python ``bytes`` handed back.
"""
import ctypes
import struct

#: RMW_GID_STORAGE_SIZE in Jazzy.
GID_SIZE = 16
#: RMW_MESSAGE_INFO_SEQUENCE_NUMBER_UNSUPPORTED.
SEQUENCE_UNSUPPORTED = 2 ** 64 - 1
_RCL_RET_OK = 0
_RCL_RET_SUBSCRIPTION_TAKE_FAILED = 401


class _Gid(ctypes.Structure):
    _fields_ = [('implementation_identifier', ctypes.c_void_p),
                ('data', ctypes.c_uint8 * GID_SIZE)]


class _MessageInfo(ctypes.Structure):
    _fields_ = [('source_timestamp', ctypes.c_int64),
                ('received_timestamp', ctypes.c_int64),
                ('publication_sequence_number', ctypes.c_uint64),
                ('reception_sequence_number', ctypes.c_uint64),
                ('publisher_gid', _Gid),
                ('from_intra_process', ctypes.c_bool)]


class _Allocator(ctypes.Structure):
    _fields_ = [('allocate', ctypes.c_void_p), ('deallocate', ctypes.c_void_p),
                ('reallocate', ctypes.c_void_p), ('zero_allocate', ctypes.c_void_p),
                ('state', ctypes.c_void_p)]


class _SerializedMessage(ctypes.Structure):
    _fields_ = [('buffer', ctypes.c_void_p), ('buffer_length', ctypes.c_size_t),
                ('buffer_capacity', ctypes.c_size_t), ('allocator', _Allocator)]


class _ErrorString(ctypes.Structure):
    _fields_ = [('str', ctypes.c_char * 1024)]   # RCUTILS_ERROR_MESSAGE_MAX_LENGTH


class TakeUnavailable(RuntimeError):
    """rcl's take with message info cannot be used here (library or layout not as expected)."""


def _library(name):
    """The already loaded shared library ``name`` (rclpy loaded it; dlopen matches the soname)."""
    try:
        return ctypes.CDLL(name, mode=ctypes.RTLD_GLOBAL)
    except OSError:
        pass
    with open('/proc/self/maps', encoding='utf-8', errors='replace') as maps:
        for line in maps:
            path = line.split()[-1] if line.strip() else ''
            if path.endswith('/' + name):
                return ctypes.CDLL(path)
    raise TakeUnavailable(f'{name} is not loaded in this process')


class SerializedTaker:
    """Takes one serialized message at a time from rcl subscriptions, with the full info.

    Call it with a subscription's ``rcl_subscription_t*`` (rclpy: ``subscription.handle
    .pointer``); returns None when nothing is waiting, else ``(data, source_timestamp [ns],
    received_timestamp [ns], publication_sequence_number, publisher_gid)`` with ``data`` the
    CDR bytes and ``publisher_gid`` the 16 GID bytes. Not thread-safe: one taker per thread.
    """

    def __init__(self):
        import rclpy.impl.implementation_singleton  # noqa: F401 - loads librcl and its rmw

        rcl = _library('librcl.so')
        rcutils = _library('librcutils.so')
        self._take = rcl.rcl_take_serialized_message
        self._take.argtypes = [ctypes.c_void_p] * 4
        self._take.restype = ctypes.c_int
        self._reset_error = rcutils.rcutils_reset_error
        self._reset_error.argtypes = []
        self._reset_error.restype = None
        error_string = rcutils.rcutils_get_error_string
        error_string.argtypes = []
        error_string.restype = _ErrorString
        self._error_string = error_string
        from rclpy.utilities import get_rmw_implementation_identifier
        self._identifier_text = get_rmw_implementation_identifier().encode()
        self._identifier = None    # its address, once a GID has shown it
        default_allocator = rcutils.rcutils_get_default_allocator
        default_allocator.argtypes = []
        default_allocator.restype = _Allocator
        self._allocator = default_allocator()
        self._init = rcutils.rcutils_uint8_array_init
        self._init.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
        self._init.restype = ctypes.c_int
        self._fini = rcutils.rcutils_uint8_array_fini
        self._fini.argtypes = [ctypes.c_void_p]
        self._fini.restype = ctypes.c_int
        self._message = _SerializedMessage()
        if self._init(ctypes.addressof(self._message), 0, ctypes.addressof(self._allocator)):
            self._reset_error()
            raise TakeUnavailable('rcutils_uint8_array_init failed')
        self._message_address = ctypes.addressof(self._message)
        self._info = _MessageInfo()
        self._info_address = ctypes.addressof(self._info)
        # One struct unpack per take reads the fields (offsets checked against ctypes' layout).
        if (_MessageInfo.publication_sequence_number.offset, _MessageInfo.publisher_gid.offset,
                _Gid.data.offset, _SerializedMessage.buffer_length.offset) != (16, 32, 8, 8):
            raise TakeUnavailable('unexpected C structure layout on this platform')
        self._info_view = memoryview(self._info).cast('B')
        self._message_view = memoryview(self._message).cast('B')
        self._unpack_info = struct.Struct('<qqQ8xQ16s').unpack_from
        self._unpack_message = struct.Struct('<QQ').unpack_from
        self._open = True

    def __call__(self, subscription_pointer):
        result = self._take(subscription_pointer, self._message_address, self._info_address,
                            None)
        if result:
            if result == _RCL_RET_SUBSCRIPTION_TAKE_FAILED:
                return None
            text = self._error_string().str.decode('utf-8', 'replace')
            self._reset_error()
            raise RuntimeError(f'rcl_take_serialized_message failed ({result}: {text})')
        source, received, sequence, identifier, gid = self._unpack_info(self._info_view)
        if identifier != self._identifier:
            self._check_identifier(identifier)
        buffer, length = self._unpack_message(self._message_view)
        return ctypes.string_at(buffer, length), source, received, sequence, gid

    def _check_identifier(self, address):
        """The GID names the rmw in use, or the layout is not the one assumed."""
        text = ctypes.string_at(address, len(self._identifier_text) + 1) if address else b''
        if text != self._identifier_text + b'\0':
            raise TakeUnavailable('rmw_message_info_t layout differs from the Jazzy headers '
                                  '(the publisher GID does not name the rmw in use)')
        self._identifier = address

    def close(self):
        """Free the serialized buffer (idempotent)."""
        if self._open:
            self._open = False
            if self._fini(self._message_address):
                self._reset_error()

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown: nothing left to free safely
            pass


def gid_hex(gid):
    """Lower-case hex text of GID bytes (or of rclpy's ``endpoint_gid`` list of ints)."""
    return bytes(gid).hex()
