"""What a person flies with: the head-up display, the stick and the window (`simpilot fly`).

`hud_spec`, `stick` and `virtual` are plain data and numpy; `window`, `inputs` and `hud` import pygame,
and only `simpilot fly` imports them.
"""

import os

# pygame prints a banner at import unless told not to (imported by the pygame modules of this package)
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
