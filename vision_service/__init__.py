"""The vision agent (thesis Chapter 5): colour-blob tracking of the box's and the robots'
markers on an overhead camera, calibrated from the data, publishing pose estimates."""
