"""Teach and repeat: routes of key images, taught once and followed by their images."""
