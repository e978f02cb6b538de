# %% [markdown]
# # The teapot's self-reflections, step by step
#
# A notebook in the percent format (open it in Jupyter with jupytext, or VS Code / PyCharm run
# the `# %%` cells; `python examples/teapot_notebook.py` runs it top to bottom and writes the
# figure to `teapot_modes.png`). It bakes the paper's table for the Utah teapot, looks into
# it with numpy, renders every mode against ray tracing and plots them with matplotlib.
#
# Conventions: +Y up, the camera's field of view vertical in degrees, images (H, W, 3) float32
# linear RGB, row 0 at the top.

# %%
import os

import numpy as np

import mirrorbake as mb

SIZE = int(os.environ.get("MIRRORBAKE_EXAMPLE_SIZE", "384"))  # the tests run it smaller
SPP = int(os.environ.get("MIRRORBAKE_EXAMPLE_SPP", "4"))

mesh = mb.load_mesh("teapot")  # or mb.Mesh(vertices, faces, normals), mb.Mesh.from_trimesh(tm)
print(mesh, "bounds", mesh.bounds)

# %% [markdown]
# ## Bake
# 257 sample rays per vertex (16 azimuths × 16 rings + the zenith), each followed on the
# object for up to K = 8 reflections. A progress bar shows on a terminal, not here.

# %%
table = mb.bake(mesh)
report = table.report
assert report is not None
print(f"{report['rays_traced']:,} rays in {report['bake_secs']:.2f} s ({report['rays_per_sec'] / 1e6:.1f} M rays/s), table {table.nbytes / 1e6:.2f} MB")

# %% [markdown]
# ## What the table holds
# `table.k[v, s]` is how many times sample `s` of vertex `v` reflects on the teapot (0: still
# on it after K). The vertices with any k ≥ 2 are where the teapot can see itself: the spout,
# the handle, the lid.

# %%
k = table.k
self_reflecting = (k != 1).any(axis=1)
print(f"{self_reflecting.mean():.1%} of the vertices see the teapot; k histogram {table.k_histogram()}")
lowest, highest = mesh.vertices[self_reflecting, 1].min(), mesh.vertices[self_reflecting, 1].max()
print(f"they span y = {lowest:.2f} .. {highest:.2f}")

# %% [markdown]
# ## Render every mode and compare with ray tracing

# %%
camera = mb.Camera(origin=(2.6, 1.6, 4.2), target=(0.0, 0.3, 0.0), fov=35.0)
truth = mb.render(mesh, mode="raytrace", env="city", camera=camera, size=(SIZE, SIZE), spp=SPP)
images = {}
for mode in ["envmap", "table-vertex", "table-pixel", "hybrid"]:
    images[mode] = mb.render(mesh, table, env="city", mode=mode, camera=camera, size=(SIZE, SIZE), spp=SPP)
    m = mb.compare(images[mode], truth)
    print(f"{mode:13s} PSNR {m['psnr_db']:5.1f} dB  FLIP {m['flip']:.4f}")
images["raytrace"] = truth

# %% [markdown]
# ## Show them

# %%
try:
    import matplotlib

    if os.environ.get("MPLBACKEND") is None and not os.environ.get("DISPLAY"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    plt = None
    print("matplotlib is not installed: pip install matplotlib to see the figure")

if plt is not None:
    fig, axes = plt.subplots(1, len(images), figsize=(3 * len(images), 3.2))
    for ax, (mode, img) in zip(axes, images.items()):
        # Linear radiance -> display: clamp and the sRGB curve (what write_image does for PNG)
        srgb = np.where(img <= 0.0031308, 12.92 * img, 1.055 * np.clip(img, 0, 1) ** (1 / 2.4) - 0.055)
        ax.imshow(np.clip(srgb, 0, 1))
        ax.set_title(mode)
        ax.axis("off")
    fig.tight_layout()
    fig.savefig("teapot_modes.png", dpi=100)
    print("wrote teapot_modes.png")
