"""The foundation every layer may import: one-line errors, the settings mechanism, the registry type, interrupts and the stop request, lazy imports, progress bars, plugins."""
