"""Renderer studies: per-stage speed (`speed_render`), image quality against a high-spp reference
(`render_quality`), and how the simulated depth sensor fails on glass (`sensor_study`)."""
