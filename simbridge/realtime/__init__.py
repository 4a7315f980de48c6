"""The simulator on the wall clock: the paced loop and the camera served as MJPEG."""
