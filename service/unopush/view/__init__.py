"""`unopush view`: a Foxglove live view of the running stack (``bridge``, ``cli``; docs/records.md)."""
