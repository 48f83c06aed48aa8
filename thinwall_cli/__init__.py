"""thinwall: chatter prediction and active control for machining thin-walled parts."""

__version__ = "0.1.0"
