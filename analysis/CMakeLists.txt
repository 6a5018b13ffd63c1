# targets of analysis/ are added as the layer lands
