# targets of cli/ are added as the layer lands
