"""Neural network building blocks shared by the plugin's policies."""
