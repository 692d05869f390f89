"""`unopush camera`: the camera endpoint for real hardware and replays.

It serves ``camera/<cam>/image`` and ``camera/<cam>/info`` exactly as the simulator does
(docs/protocol.md), from a V4L2/UVC device, a video file or image folder, or an Intel RealSense, so
the perception sidecar cannot tell them apart."""
