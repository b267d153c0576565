"""The learned road detector: road probability per pixel from an ONNX model (ONNX Runtime, CPU)."""
