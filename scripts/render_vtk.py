#!/usr/bin/env python3
"""Renders one step of a `hetsim run --vtk DIR` time series to a PNG, with
VTK's offscreen rendering, as ParaView would show it: the particles as discs
of their radius coloured by speed, the bodies filled, the walls as lines.

    scripts/render_vtk.py DIR OUT.png [--step N] [--size 960x480]

The step defaults to the last one in DIR/particles.pvd. Needs Debian's
python3-vtk9 (run it with /usr/bin/python3). Without a display, VTK 9.1's
X11 render window needs one: run it under xvfb-run (README, "ParaView time
series").
"""
import argparse
import os
import sys
import xml.etree.ElementTree as ET

try:
    import vtkmodules.vtkRenderingOpenGL2  # noqa: F401 (registers the OpenGL render window)
    import numpy as np
    from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
    from vtkmodules.vtkCommonCore import vtkLookupTable
    from vtkmodules.vtkFiltersCore import vtkGlyph3D
    from vtkmodules.vtkFiltersSources import vtkRegularPolygonSource
    from vtkmodules.vtkIOImage import vtkPNGWriter
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader
    from vtkmodules.vtkRenderingAnnotation import vtkScalarBarActor
    from vtkmodules.vtkRenderingCore import (vtkActor, vtkPolyDataMapper, vtkRenderer, vtkRenderWindow,
                                             vtkWindowToImageFilter)
except ImportError as e:
    sys.exit(f"render_vtk.py: VTK's Python module is missing ({e}): install Debian's python3-vtk9")


def series_file(folder, name, step):
    """The file of `step` in NAME.pvd (the last one when step is None), or None."""
    pvd = os.path.join(folder, name + ".pvd")
    if not os.path.exists(pvd):
        return None
    files = [d.get("file") for d in ET.parse(pvd).getroot().iter("DataSet")]
    if step is None:
        return os.path.join(folder, files[-1]) if files else None
    wanted = f"{name}_{step:06d}.vtp"
    if wanted not in files:
        sys.exit(f"render_vtk.py: {pvd} has no step {step}")
    return os.path.join(folder, wanted)


def read(path):
    reader = vtkXMLPolyDataReader()
    reader.SetFileName(path)
    reader.Update()
    return reader.GetOutput()


def actor_of(data, colour=None, line_width=None):
    mapper = vtkPolyDataMapper()
    mapper.SetInputData(data)
    mapper.ScalarVisibilityOff()
    actor = vtkActor()
    actor.SetMapper(mapper)
    if colour:
        actor.GetProperty().SetColor(*colour)
    if line_width:
        actor.GetProperty().SetLineWidth(line_width)
    return actor


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder")
    parser.add_argument("out")
    parser.add_argument("--step", type=int)
    parser.add_argument("--size", default="960x480")
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.split("x"))

    particles_path = series_file(args.folder, "particles", args.step)
    if particles_path is None:
        sys.exit(f"render_vtk.py: no particles.pvd with steps in {args.folder}")
    particles = read(particles_path)
    # The glyph filter takes the velocity as its orientation vectors, so the
    # speed rides along as a scalar array of its own.
    speed = np.linalg.norm(vtk_to_numpy(particles.GetPointData().GetArray("velocity")), axis=1).astype(np.float32)
    speed_array = numpy_to_vtk(speed, deep=1)
    speed_array.SetName("speed")
    particles.GetPointData().AddArray(speed_array)
    # Discs: a unit 24-gon per particle, scaled by its radius.
    disc = vtkRegularPolygonSource()
    disc.SetNumberOfSides(24)
    disc.SetRadius(1.0)
    glyphs = vtkGlyph3D()
    glyphs.SetInputData(particles)
    glyphs.SetSourceConnection(disc.GetOutputPort())
    glyphs.SetInputArrayToProcess(0, 0, 0, 0, "radius")  # the scale
    glyphs.SetScaleModeToScaleByScalar()
    glyphs.SetScaleFactor(1.0)
    glyphs.OrientOff()
    glyphs.Update()
    top = max(float(speed.max()), 1e-6)
    table = vtkLookupTable()
    table.SetHueRange(0.667, 0.0)  # blue (still) to red (fast)
    table.SetRange(0.0, top)
    table.Build()
    mapper = vtkPolyDataMapper()
    mapper.SetInputConnection(glyphs.GetOutputPort())
    mapper.SetScalarModeToUsePointFieldData()
    mapper.SelectColorArray("speed")
    mapper.SetLookupTable(table)
    mapper.UseLookupTableScalarRangeOn()
    particle_actor = vtkActor()
    particle_actor.SetMapper(mapper)

    renderer = vtkRenderer()
    renderer.SetBackground(1.0, 1.0, 1.0)
    renderer.AddActor(particle_actor)
    step = int(particles.GetFieldData().GetArray("step").GetValue(0))
    bodies_path = series_file(args.folder, "bodies", step) if os.path.exists(os.path.join(args.folder, "bodies.pvd")) else None
    if bodies_path:
        renderer.AddActor(actor_of(read(bodies_path), colour=(0.55, 0.45, 0.35)))
    walls_path = series_file(args.folder, "walls", step) if os.path.exists(os.path.join(args.folder, "walls.pvd")) else None
    if walls_path:
        renderer.AddActor(actor_of(read(walls_path), colour=(0.1, 0.1, 0.1), line_width=3))
    bar = vtkScalarBarActor()
    bar.SetLookupTable(table)
    bar.SetTitle("speed (m/s)")
    bar.SetNumberOfLabels(3)
    bar.SetOrientationToVertical()
    bar.SetPosition(0.9, 0.1)
    bar.SetWidth(0.08)
    bar.SetHeight(0.8)
    for text in (bar.GetTitleTextProperty(), bar.GetLabelTextProperty()):
        text.SetColor(0.0, 0.0, 0.0)
        text.ShadowOff()
        text.ItalicOff()
    renderer.AddActor2D(bar)
    renderer.ResetCamera()
    renderer.GetActiveCamera().Zoom(1.5)

    window = vtkRenderWindow()
    window.SetOffScreenRendering(1)
    window.SetSize(width, height)
    window.AddRenderer(renderer)
    window.Render()
    image = vtkWindowToImageFilter()
    image.SetInput(window)
    image.ReadFrontBufferOff()
    image.Update()
    writer = vtkPNGWriter()
    writer.SetFileName(args.out)
    writer.SetInputConnection(image.GetOutputPort())
    writer.Write()
    print(f"wrote {args.out}: step {step} of {args.folder}")


if __name__ == "__main__":
    main()
