"""fisheye-follow: end-to-end vehicle following from one monocular fisheye camera."""

__version__ = "0.1.0"
