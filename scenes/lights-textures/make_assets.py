"""Makes the images of scenes/lights-textures.xml and scenes/envmap-hdr.xml (deterministic):
env.exr (64x32 lat-long sky: a gradient, a coloured band and a bright blob), env.hdr (the
same as Radiance RGBE, written by Mitsuba), tex.png (16x16 8-bit sRGB pattern)."""
import numpy as np
import mitsuba as mi
mi.set_variant("scalar_rgb")
W, H = 64, 32
y, x = np.mgrid[0:H, 0:W]
t = (y + 0.5) / H
u = (x + 0.5) / W
sky = np.stack([0.3 + 0.5 * (1 - t), 0.4 + 0.4 * (1 - t), 0.6 + 0.6 * (1 - t)], -1)
sky[(t > 0.55) & (t < 0.65)] *= np.array([1.5, 0.6, 0.3])       # a warm horizon band
blob = np.exp(-(((u - 0.3) / 0.03) ** 2 + ((t - 0.3) / 0.05) ** 2))
sky += 25.0 * blob[..., None] * np.array([1.0, 0.9, 0.7])
sky *= (0.6 + 0.4 * np.cos(2 * np.pi * u))[..., None] * 0.5 + 0.5
env = sky.astype(np.float32)
mi.Bitmap(env).write("env.exr")
mi.Bitmap(env).write("env.hdr")
T = 16
ty, tx = np.mgrid[0:T, 0:T]
tex = np.stack([tx * 16 + 8, ty * 16 + 8, ((tx // 4 + ty // 4) % 2) * 200 + 30], -1).astype(np.uint8)
mi.Bitmap(tex, pixel_format=mi.Bitmap.PixelFormat.RGB).write("tex.png")
