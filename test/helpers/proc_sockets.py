"""What the kernel says about a process's sockets and locks (/proc), for the DDS tests.

Independent of DDS: the sockets of a process are the ``socket:[inode]`` links in
``/proc/PID/fd``, matched against the kernel's tables ``/proc/PID/net/udp`` and ``udp6``; the
``flock`` locks a process holds are the FLOCK lines of ``/proc/locks``.
"""
import collections
import ipaddress
import os

UdpSocket = collections.namedtuple('UdpSocket', 'family address port inode')


def socket_inodes(pid):
    """Inodes of the sockets process ``pid`` has open (set of int)."""
    inodes = set()
    directory = f'/proc/{pid}/fd'
    for fd in os.listdir(directory):
        try:
            target = os.readlink(os.path.join(directory, fd))
        except OSError:           # closed meanwhile
            continue
        if target.startswith('socket:['):
            inodes.add(int(target[8:-1]))
    return inodes


def _address(hex_address):
    raw = bytes.fromhex(hex_address)
    # The kernel prints the address as 32-bit words in host (little-endian) byte order.
    raw = b''.join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
    return ipaddress.ip_address(raw)


def udp_table(pid):
    """{inode: UdpSocket} of the UDP sockets in the network namespace of ``pid``."""
    table = {}
    for family in ('udp', 'udp6'):
        try:
            with open(f'/proc/{pid}/net/{family}') as stream:
                next(stream)
                for line in stream:
                    fields = line.split()
                    address, port = fields[1].split(':')
                    inode = int(fields[9])
                    table[inode] = UdpSocket(family, _address(address), int(port, 16), inode)
        except FileNotFoundError:
            continue
    return table


def udp_sockets(pid):
    """The UDP sockets of process ``pid`` (list of UdpSocket, sorted by address and port)."""
    table = udp_table(pid)
    return sorted((table[i] for i in socket_inodes(pid) if i in table),
                  key=lambda s: (s.family, str(s.address), s.port))


def local_ipv4_addresses():
    """The IPv4 addresses of this machine's interfaces other than loopback (from the kernel's
    routing table of local addresses, /proc/net/fib_trie)."""
    addresses, previous = set(), None
    with open('/proc/net/fib_trie') as stream:
        for line in stream:
            text = line.strip()
            if text.startswith('/32 host LOCAL') and previous:
                address = ipaddress.ip_address(previous)
                if not address.is_loopback:
                    addresses.add(address)
            previous = text.split()[-1] if text.startswith(('|--', '+--')) else None
    return addresses


def ephemeral_port_range():
    """(low, high) of the kernel's ephemeral ports (what bind(port 0) draws from)."""
    with open('/proc/sys/net/ipv4/ip_local_port_range') as stream:
        low, high = stream.read().split()
    return int(low), int(high)


def flock_inodes(pid):
    """Inodes of the files process ``pid`` holds an flock on (set of int), from /proc/locks."""
    inodes = set()
    with open('/proc/locks') as stream:
        for line in stream:
            fields = line.split()
            if len(fields) >= 6 and fields[1] == 'FLOCK' and fields[4] == str(pid):
                inodes.add(int(fields[5].rsplit(':', 1)[1]))
    return inodes


def files_by_inode(directory, inodes):
    """Names of the files in ``directory`` whose inode is in ``inodes`` (set of str)."""
    names = set()
    for entry in os.scandir(directory):
        try:
            if entry.inode() in inodes:
                names.add(entry.name)
        except OSError:
            continue
    return names
