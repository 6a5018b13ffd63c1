# targets of branches/ are added as the layer lands
