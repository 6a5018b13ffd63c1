# targets of snapshot/ are added as the layer lands
