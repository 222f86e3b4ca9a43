"""The pictures of the README and docs, made from the real program (`python -m
armhand.tools.pictures`), and the headless viewers they and the viewer tests use."""
