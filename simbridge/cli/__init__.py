"""The ``simbridge`` command line: ``serve`` (default), ``fly``, ``camera --follow``."""
