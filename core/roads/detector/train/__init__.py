"""Training the learned road detector (PyTorch; the ``train`` extra: ``pip install 'delineate[train]'``).

Modules: :mod:`.network` (the U-Net), :mod:`.loop` (crops, augmentation, loss, checkpoints,
validation), :mod:`.export` (ONNX with the metadata the inference side reads) and
:mod:`.metrics` (pixel and centre-line scores; numpy only). Importing this package imports no
PyTorch; its modules do.
"""
