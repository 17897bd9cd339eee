"""An offscreen software rasteriser for skeletons and markers (``mocapctl render``).

Built like tinyrenderer, in layers that are each tested on their own:

* ``camera``    – plain numpy 4×4 matrices: ``lookat``, ``perspective``, ``viewport``,
  an orbit camera and automatic framing of a take;
* ``kernels``   – the numba kernels (triangle fill with z-buffer, back-face
  culling, Lambert + ambient shading; ground plane; contact shadows; box
  downsampling), writing into buffers passed in;
* ``reference`` – the same in plain numpy, what the tests compare the kernels with;
* ``scene``     – unit meshes made once with trimesh, posed per frame with numpy;
* ``renderer``  – framing, the camera for it, and a frame renderer owning its buffers:
  positions -> pixels (the rendering API);
* ``takes``     – what to render: any file or stream ``formats.open`` reads, as positions;
* ``job``       – the render job: a take -> frames (resampled to the output rate) -> a sink;
* ``writers``   – mp4 / gif / png / png-folder writers and the background encoder thread.

No module here knows click; errors are :class:`mocapctl.raster.errors.RenderError`.
"""
