"""Write a matplotlib figure, or a text file, completely or not at all (no ROS import).

The content is written into a temporary file in the destination's directory, flushed to disk,
and renamed over the destination (``os.replace``, atomic on POSIX). A write error (disk full,
permissions, a missing directory) leaves neither a partial file nor the temporary file, and
is raised as one FlappingInputError line naming the path.
"""
import os
import tempfile

from flapping_ros.util.errors import FlappingInputError


def _write_atomically(path, what, mode, write):
    """Call ``write(stream)`` on a temporary file next to ``path``, then rename it to ``path``."""
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    name = os.path.basename(path)
    temporary = None
    try:
        descriptor, temporary = tempfile.mkstemp(prefix=f'.{name}.', suffix='.tmp',
                                                 dir=directory)
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(temporary, 0o666 & ~mask)   # the mode a plain open() would have given
        with os.fdopen(descriptor, mode, **({} if 'b' in mode else {'encoding': 'utf-8'})) \
                as stream:
            write(stream)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
        temporary = None
    except OSError as error:
        raise FlappingInputError(
            f'cannot write {what}{path}: {error.strerror or error}; nothing was written '
            'there (free space, or choose another directory)') from None
    finally:
        if temporary is not None:
            try:
                os.unlink(temporary)
            except OSError:
                pass
    return path


def save_figure(figure, path, **options):
    """``figure.savefig(path, **options)``, atomically; returns ``path``.

    Parameters
    ----------
    figure : matplotlib.figure.Figure
    path : str or os.PathLike
        Destination; its extension gives the format unless ``format`` is in ``options``.
    **options
        Passed to ``savefig`` (e.g. ``dpi``).
    """
    name = os.path.basename(os.fspath(path))
    fmt = options.pop('format', None) or (os.path.splitext(name)[1][1:].lower() or 'png')
    return _write_atomically(path, 'figure ', 'wb',
                             lambda stream: figure.savefig(stream, format=fmt, **options))


def write_text_atomic(path, text):
    """Write ``text`` (UTF-8) to ``path`` atomically; returns ``path``."""
    return _write_atomically(path, '', 'w', lambda stream: stream.write(text))


__all__ = ['save_figure', 'write_text_atomic']
