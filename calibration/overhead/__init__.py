"""The tripod's overhead videos: ball and car detection, the camera, floor tracks."""
