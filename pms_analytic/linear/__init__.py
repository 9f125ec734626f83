"""Linear vibration about a solved operating point: modes and decoupling (``modes``), the
frequency response (``frf``) and the engine excitations (``excitation``)."""
