"""Moved: see safe_deepc_gym.data.storage."""

from safe_deepc_gym.data.storage import FORMAT_VERSION, load_data, save_data

__all__ = ["FORMAT_VERSION", "load_data", "save_data"]
