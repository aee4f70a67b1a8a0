"""The operator's console: drive the board live from a web page, and run missions on it.

``featherstar console --port PORT`` serves a local page (``server``) that is a thin view of the
host's state machine (``session``), which owns the driver (``featherstar.device.Device``), keeps
the link alive while a page controls it, and records everything to a JSON Lines session file
(``recorder``, schema in docs/console.md). ``featherstar device mission`` runs an events file on the
board (``mission``). Page input is checked in ``commands`` before anything reaches the board.

Importing this package needs nothing beyond featherstar's own dependencies; the web server needs
the ``featherstar[console]`` extra (Starlette, uvicorn, websockets), imported only when it starts.
"""
