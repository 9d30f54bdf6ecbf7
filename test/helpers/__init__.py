"""Test helpers (not tests): child processes, live and synthetic recordings, bag damage, /proc.

Imported as ``helpers.<module>``; ``test/`` is on ``sys.path`` because pytest puts the directory
of ``test/conftest.py`` there (rootdir-relative "prepend" import mode).
"""
