//! Asset tools: generated geometry and baked lightmaps for downpour scenes.
