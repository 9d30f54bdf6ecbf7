"""The folder a command or pipeline writes its files into, checked before any work (no ROS)."""
import os

from flapping_ros.util.errors import FlappingInputError


def prepare_output_directory(path, label='output directory'):
    """Create ``path`` (and parents) and check that a file can be written there.

    Parameters
    ----------
    path : str or os.PathLike
        The directory.
    label : str
        How the one-line error names it, e.g. ``'--out'`` in a command.

    Returns
    -------
    str
        ``path``.

    Raises
    ------
    FlappingInputError
        ``<label> <path>: cannot create the directory (...)`` or ``... not writable (...)``.
    """
    path = os.fspath(path)
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as error:
        raise FlappingInputError(
            f'{label} {path}: cannot create the directory ({error.strerror})') from None
    probe = os.path.join(path, '.write_test')
    try:
        with open(probe, 'w', encoding='utf-8') as stream:
            stream.write('')
        os.remove(probe)
    except OSError as error:
        raise FlappingInputError(f'{label} {path}: not writable ({error.strerror})') from None
    return path
