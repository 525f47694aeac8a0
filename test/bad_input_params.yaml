# Overlay for test/nodelet_bad_input.test: a small image limit, so a 640x480 frame is "huge".
max_image_pixels: 200000
