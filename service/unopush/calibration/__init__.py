"""`unopush calibrate`: camera intrinsics (chessboard or ChArUco), the camera in the table frame
(AprilTags lying flat at known positions) and the table frame in the robot base frame (touched
points). Each step writes one versioned file (``schema: 1``) atomically; docs/hardware.md gives the
procedure."""
