# vision: capture, detection, reconstruction (issue 6).
