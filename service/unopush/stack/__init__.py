"""Process orchestration: the supervisor of the whole stack (`unopush up`, `unopush demo`) and the
in-Python Zenoh router (`unopush router`). The control loop itself is ``unopush.service``."""
