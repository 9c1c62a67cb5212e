"""What the commands and the trainers write: files whole or not at all, and animations.

:mod:`.files` writes through a temporary file and a rename, :mod:`.media` writes GIFs and
MP4s that way, and :mod:`.interrupts` holds SIGTERM and Ctrl-C to the safe points between.
"""
