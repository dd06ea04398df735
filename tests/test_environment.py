"""The installed stack: packages that are easy to break by installing another."""

import importlib


def test_one_working_cv2():
    """sapien and robosuite pull opencv-python, others opencv-python-headless: both provide
    cv2, and a half-overwritten pair fails at import."""
    cv2 = importlib.import_module("cv2")
    assert cv2.imencode(".png", __import__("numpy").zeros((4, 4, 3), dtype="uint8"))[0]


def test_torch_is_the_cpu_build():
    torch = importlib.import_module("torch")
    assert torch.__version__.startswith("2.13.0")
    assert not torch.cuda.is_available()
