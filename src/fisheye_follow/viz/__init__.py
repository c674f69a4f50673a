"""Pictures and videos: depth colour maps, mask overlays, waypoints in the fisheye image, strips."""
