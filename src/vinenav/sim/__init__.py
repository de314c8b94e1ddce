"""The vineyard simulator: a Husky in vineyard rows on PyBullet, recording every sensor.

``scenario`` (models and presets) → ``terrain`` + ``layout`` → ``world`` (PyBullet bodies) →
``vehicle`` driven by ``plans`` → ``sensors`` → ``runner`` (the loop that writes the recording).
The simulator's ground truth leaves this package only as the recorded ``/ground_truth/odom``.
"""
