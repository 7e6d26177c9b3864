"""Render the stress of a run's last snapshot with ParaView: a manual check, not run by CI.

Usage (Debian: apt-get install paraview python3-paraview xvfb):
    xvfb-run -a pvpython tests/python/paraview_stress_png.py OUT/result.xdmf stress.png

Opens result.xdmf with ParaView's XDMF reader (the one that keeps the block names), extracts the
`triangles` block by name, goes to the last time step and colours by σyy (component 4 of the
3×3 `stress` tensor, row by row), with a scalar bar in Pa.
"""

import sys

from paraview.simple import (  # noqa: F401
    ColorBy,
    ExtractBlock,
    GetActiveViewOrCreate,
    GetAnimationScene,
    GetColorTransferFunction,
    GetScalarBar,
    MergeBlocks,
    Render,
    ResetCamera,
    SaveScreenshot,
    Show,
    XDMFReader,
)

xdmf, png = sys.argv[1], sys.argv[2]
reader = XDMFReader(FileNames=[xdmf])
times = list(reader.TimestepValues)
GetAnimationScene().UpdateAnimationUsingDataTimeSteps()
for block in ("triangles", "cohesive"):
    merged = MergeBlocks(Input=ExtractBlock(Input=reader, Selectors=[f"/Root/{block}"]))
    counts = []
    for t in (times[0], times[-1]):
        merged.UpdatePipeline(t)
        counts.append(merged.GetDataInformation().GetNumberOfCells())
    print(f"ExtractBlock /Root/{block} + MergeBlocks: cells at the first and last step {counts}")
tri = ExtractBlock(Input=reader, Selectors=["/Root/triangles"])
tri.UpdatePipeline(times[-1])
stress = tri.CellData["stress"]
print("stress:", stress.GetNumberOfComponents(), "components; σyy range",
      stress.GetRange(4), "Pa at t =", times[-1], "s")
view = GetActiveViewOrCreate("RenderView")
view.ViewSize = [900, 1300]
view.ViewTime = times[-1]
view.InteractionMode = "2D"
shown = Show(tri, view)
ColorBy(shown, ("CELLS", "stress", "4"))
lut = GetColorTransferFunction("stress")
lut.VectorMode = "Component"
lut.VectorComponent = 4
shown.RescaleTransferFunctionToDataRange(False, True)
shown.SetScalarBarVisibility(view, True)
bar = GetScalarBar(lut, view)
bar.Title = "stress yy (Pa)"
bar.ComponentTitle = ""
ResetCamera(view)
Render(view)
SaveScreenshot(png, view, ImageResolution=[900, 1300])
print("saved", png)
