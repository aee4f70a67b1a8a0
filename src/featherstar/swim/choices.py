"""Names of the swim's model choices, importable without numpy (the CLI's ``choices``).

FEATHER_DRAG: how the feathers' thrust and drag meet the body's motion (``SwimOptions.feather_drag``;
the stream model fills the tables' stream-speed axis). FEATHERS: the feathers' model
(``SwimOptions.feathers``): thrust tables made beforehand, or flexible chains integrated with the
body (``featherstar.swim.flexible``).
"""

FEATHER_DRAG = ("quasi-steady", "flapping", "stream")
FEATHERS = ("tables", "flexible")
