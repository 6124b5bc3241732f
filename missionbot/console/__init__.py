"""The operator's live view: terminal status (terminal.py) and the web page (web.py). Reads only
the Snapshot the tick publishes; acts only through the executive's inputs, as the pad does."""
