"""Choosing a torch device: ``"auto"`` picks CUDA when one is present, else the CPU."""

from __future__ import annotations


def resolve_device(device="auto"):
    """Turn ``"auto"``, ``"cpu"``, ``"cuda"``, ``"cuda:1"`` or a ``torch.device`` into a ``torch.device``.

    ``"auto"`` means CUDA if ``torch.cuda.is_available()``, otherwise the CPU. Asking for CUDA on a
    machine without it is an error (silently falling back would make timings lie).
    """
    import torch

    if isinstance(device, torch.device):
        resolved = device
    elif device is None or device == "auto":
        resolved = torch.device("cuda" if torch.cuda.is_available() else "cpu")
    elif isinstance(device, str):
        try:
            resolved = torch.device(device)
        except RuntimeError as exc:
            raise ValueError(f"unknown device {device!r}: use 'auto', 'cpu' or 'cuda[:N]'") from exc
    else:
        raise TypeError(f"device must be a string or torch.device, got {type(device).__name__}")
    if resolved.type == "cuda" and not torch.cuda.is_available():
        raise RuntimeError(f"device {device!r} was requested but CUDA is not available; use 'auto' or 'cpu'")
    return resolved
