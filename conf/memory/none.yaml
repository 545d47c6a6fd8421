# "Off": every call sees the whole history.
name: none
