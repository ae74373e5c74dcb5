"""The application: the ``klfd`` command's stage runners and the web pages'
servers, on top of ``klfd``, ``recorder``, ``evaluation`` and
``viewer_blueprints``.

- ``station/``: the browser teaching station (``klfd station``).
"""
